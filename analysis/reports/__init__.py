"""Reports in HTML and Markdown, and their figures.

The generic document blocks (:mod:`~analysis.reports.document`), the figures, the paper's
claims (:mod:`~analysis.reports.claims`), and the reports of a reproduce run
(:mod:`~analysis.reports.reproduce`) and of a tournament (:mod:`~analysis.reports.tournament`).
"""
