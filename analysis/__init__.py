"""Analysis of results: equilibria, regret curves and reports, on tidy pandas frames."""
