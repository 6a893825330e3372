"""The report of a run (analysis.reports.reproduce) and its figures, on synthetic tables."""

from __future__ import annotations

import base64
import doctest
import importlib
import io
import itertools
import json
import math
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from analysis.reports import document, plots, reproduce
from analysis.reports.plots import (
    assessment_plot,
    assessment_summary,
    confidence_interval,
    game_value_plot,
    lane_use_plot,
    mwal_plot,
    weights_plot,
)
from analysis.reports.reproduce import ReportError, load_results, write_report
from nature_game.base.errors import ParameterError
from nature_game.learning.assessment import EXPLOITABILITY_COLUMNS
from nature_game.learning.pipeline import QUICK

PRIMITIVES = [f"R{k}" for k in range(1, 9)]
ROADS = list("abcdefghijk")
LENGTHS = dict(zip(ROADS, [10] * 5 + [15] * 4 + [30, 45], strict=True))
FEATURES = [f"lane_{lane}" for lane in range(5)] + ["no_collision"]
PNG = b"\x89PNG\r\n\x1a\n"
SECTIONS = [
    "Run",
    "Primitives (figure 3)",
    "Composition (figures 4 and 5)",
    "Assessment (figures 7 and 8)",
    "MWAL convergence",
    "The paper's claims",
]
#: How many figures each table gives in the report (the composition's four: its two game-value
#: figures, and the weights figures it draws with the composites').
FIGURES = {"primitives": 1, "composition": 4, "assessment": 2, "mwal": 1}
#: The figures lost without a table: the composites' are the two weights figures.
LOST = {**FIGURES, "composites": 2}
#: The composed roads of the synthetic tables, and their regions.
COMPOSED = {"fig4": 3, "fig5": 4, "a": 2, "j": 6}


# --- synthetic tables, with the exact schemas of the report's contract -------------------------


def primitives_table(rng: np.random.Generator) -> pd.DataFrame:
    rows = []
    for primitive in PRIMITIVES:
        for driver in ("expert", "apprentice"):
            use = rng.dirichlet(np.ones(5))
            collisions = float(rng.uniform(0.0, 0.1))
            rows += [(primitive, driver, lane, float(use[lane]), collisions) for lane in range(5)]
    return pd.DataFrame(
        rows, columns=["primitive", "driver", "lane", "lane_use", "collisions_per_step"]
    )


def composition_table(rng: np.random.Generator, iterations: int = 20) -> pd.DataFrame:
    rows = []
    for road, count in COMPOSED.items():
        for region in range(count):
            for iteration in range(1, iterations + 1):
                weights = rng.dirichlet(np.ones(8))
                value = float(np.clip(1 - 0.5 / math.sqrt(iteration) + rng.normal(0, 0.01), 0, 1))
                rows += [
                    (road, region, iteration, primitive, float(weights[k]), value)
                    for k, primitive in enumerate(PRIMITIVES)
                ]
    return pd.DataFrame(
        rows, columns=["road", "region", "iteration", "primitive", "weight", "game_value"]
    )


def composites_table(rng: np.random.Generator) -> pd.DataFrame:
    """The weights the composite plays on the composed roads, as ``composites.parquet`` holds
    them: drawn afresh, as ``w(T+1)`` is a step past the log's last iteration ``w(T)``."""
    rows = [
        (road, region, primitive, float(weight))
        for road, count in COMPOSED.items()
        for region in range(count)
        for primitive, weight in zip(PRIMITIVES, rng.dirichlet(np.ones(8)), strict=True)
    ]
    return pd.DataFrame(rows, columns=["road", "region", "primitive", "weight"])


def assessment_table(rng: np.random.Generator, seeds: int = 3) -> pd.DataFrame:
    rows = []
    for road in ROADS:
        for policy in [*PRIMITIVES, "composite"]:
            for seed in range(seeds):
                deviations, collisions = rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.1)
                rows.append((road, policy, seed, 4500, float(deviations), float(collisions)))
    return pd.DataFrame(
        rows,
        columns=["road", "policy", "seed", "steps", "deviations_per_step", "collisions_per_step"],
    )


def mwal_table(rng: np.random.Generator, iterations: int = 15) -> pd.DataFrame:
    rows = []
    for primitive in PRIMITIVES:
        expert = rng.uniform(-1, 1, len(FEATURES))
        for iteration in range(1, iterations + 1):
            weights = rng.dirichlet(np.ones(len(FEATURES)))
            mu = expert + rng.normal(0, 1 / iteration, len(FEATURES))
            game = rng.uniform(0, 1, len(FEATURES))
            value = 1 - 1 / (iteration + 1)
            rows += [
                (primitive, iteration, feature, weights[k], mu[k], expert[k], game[k], value)
                for k, feature in enumerate(FEATURES)
            ]
    return pd.DataFrame(
        rows,
        columns=[
            "primitive",
            "iteration",
            "feature",
            "weight",
            "mu",
            "mu_expert",
            "game",
            "value",
        ],
    )


def run_metadata() -> dict:
    return {
        "seed": 7,
        "quick": True,
        "version": "0.1.0",
        "road_lengths": LENGTHS,
        "stages": {"primitives": 12.5, "composition": 30.25, "assessment": 4.0},
    }


def write_tables(directory: Path, seed: int = 2010, skip: tuple[str, ...] = ()) -> Path:
    rng = np.random.default_rng(seed)
    makers = {
        "primitives": primitives_table,
        "composition": composition_table,
        "assessment": assessment_table,
        "mwal": mwal_table,
        "composites": composites_table,  # last, so that the other tables draw as before
    }
    directory.mkdir(parents=True, exist_ok=True)
    for name, make in makers.items():
        table = make(rng)
        if name not in skip:
            table.to_parquet(directory / f"{name}.parquet", index=False)
    if "run" not in skip:
        (directory / "run.json").write_text(json.dumps(run_metadata()), encoding="utf-8")
    return directory


# --- reading the report back ----------------------------------------------------------------


class Page(HTMLParser):
    """The headings, images, tables and every attribute of an HTML page."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.headings: list[tuple[str, str]] = []
        self.images: list[dict[str, str | None]] = []
        self.tables = 0
        self.attributes: list[tuple[str, str | None]] = []
        self.open: list[str] = []
        self._heading: list[str] | None = None
        self.text: list[str] = []
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        self.attributes += attrs
        if tag != "code":  # inline text stays together, blocks and cells are set apart
            self.text.append(" ")
        if tag in {"h1", "h2", "h3"}:
            self._heading = []
        elif tag == "img":
            self.images.append(dict(attrs))
        elif tag == "table":
            self.tables += 1
        if tag not in {"img", "meta"}:
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open[-1] == tag, f"</{tag}> closes {self.open[-1:]}"
        self.open.pop()
        if tag != "code":
            self.text.append(" ")
        if tag in {"h1", "h2", "h3"}:
            self.headings.append((tag, "".join(self._heading or [])))
            self._heading = None

    def handle_data(self, data):
        self.text.append(data)
        if self._heading is not None:
            self._heading.append(data)

    def heading_texts(self, level: str) -> list[str]:
        return [text for tag, text in self.headings if tag == level]

    def all_text(self) -> str:
        return " ".join("".join(self.text).split())


def read_page(path: Path) -> Page:
    page = Page(path.read_text(encoding="utf-8"))
    assert page.open == [], f"unclosed tags: {page.open}"
    return page


def decode_image(source: str) -> np.ndarray:
    prefix = "data:image/png;base64,"
    assert source.startswith(prefix), source[:40]
    data = base64.b64decode(source[len(prefix) :], validate=True)
    assert data.startswith(PNG)
    return matplotlib.image.imread(io.BytesIO(data), format="png")


def assert_real_image(image: np.ndarray) -> None:
    height, width = image.shape[:2]
    assert height >= 100 and width >= 100, image.shape
    colours = np.round(image[..., :3].reshape(-1, 3) * 255).astype(np.int64)
    assert np.ptp(colours, axis=0).max() > 50, "a single flat colour"
    assert len(np.unique(colours @ np.array([1, 256, 65536]))) > 20, "hardly any colours"


def markdown_tables(directory: Path) -> dict[str, pd.DataFrame]:
    """Every table of report.md, by its caption (the paragraph just above it), as text."""
    blocks = (directory / "report.md").read_text(encoding="utf-8").split("\n\n")
    tables = {}
    for caption, block in itertools.pairwise(blocks):
        if block.startswith("| "):
            lines = block.strip().splitlines()
            cells = [[cell.strip() for cell in line.strip("|").split(" | ")] for line in lines]
            tables[caption] = pd.DataFrame(cells[2:], columns=cells[0])
    return tables


def table_named(directory: Path, start: str) -> pd.DataFrame:
    found = [
        table for caption, table in markdown_tables(directory).items() if caption.startswith(start)
    ]
    assert len(found) == 1, start
    return found[0]


@pytest.fixture(scope="module")
def full_run(tmp_path_factory) -> tuple[Path, Path]:
    plt.close("all")
    directory = write_tables(tmp_path_factory.mktemp("run") / "results")
    return directory, write_report(directory)


# --- the full report -------------------------------------------------------------------------


def test_write_report_returns_the_html_path(full_run):
    directory, path = full_run
    assert path == directory / "report.html"
    assert path.is_file() and (directory / "report.md").is_file()
    assert not list(directory.glob(".*.tmp")), "temporary files left behind"


def test_html_has_every_section_and_parses(full_run):
    _, path = full_run
    page = read_page(path)
    assert page.heading_texts("h1") == ["nature-game: reproduction report"]
    assert page.heading_texts("h2") == SECTIONS
    assert page.heading_texts("h3") == [
        "Road fig4 (figure 4)",
        "Road fig5 (figure 5)",
        "Final weights on every composed road",
    ]
    # run metadata (2), lane use (1), final weights (1), assessment (2), MWAL (1), claims (2)
    assert page.tables == 9
    assert "not in this run" not in page.all_text()


def test_html_embeds_every_figure_as_a_real_png(full_run):
    _, path = full_run
    page = read_page(path)
    assert len(page.images) == sum(FIGURES.values()) == 8
    for image in page.images:
        assert_real_image(decode_image(image["src"]))
        assert image.get("alt")


def test_html_is_self_contained(full_run):
    _, path = full_run
    text = path.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text
    page = read_page(path)
    for name, value in page.attributes:
        if name in {"src", "href"}:
            assert value.startswith(("data:image/png;base64,", "#")), value[:60]
    assert "<script" not in text and "<link" not in text and "@import" not in text


def test_html_shows_the_run_metadata_and_the_tables(full_run):
    _, path = full_run
    text = read_page(path).all_text()
    for shown in ("seed 7", "quick true", "version 0.1.0", "k: 45", "composition 30.2"):
        assert shown in text, shown
    assert "total 46.8" in text  # 12.5 + 30.25 + 4.0, to one decimal
    assert "R3 apprentice" in text and "R3 expert" in text
    assert "primitive average" in text and "±" in text
    assert "max |mu - mu_expert| (final)" in text


def test_markdown_links_figures_that_exist(full_run):
    directory, _ = full_run
    markdown = (directory / "report.md").read_text(encoding="utf-8")
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)
    assert len(links) == 8
    for link in links:
        assert not Path(link).is_absolute() and link.startswith("figures/")
        figure = directory / link
        assert figure.is_file(), link
        assert figure.read_bytes().startswith(PNG)
    for section in SECTIONS:
        assert f"\n## {section}\n" in markdown
    assert "| road | region | iterations |" in markdown


def test_the_markdown_and_html_figures_are_the_same(full_run):
    directory, path = full_run
    embedded = [base64.b64decode(image["src"].split(",", 1)[1]) for image in read_page(path).images]
    markdown = (directory / "report.md").read_text(encoding="utf-8")
    files = [(directory / link).read_bytes() for link in re.findall(r"\]\(([^)]+)\)", markdown)]
    assert embedded == files


def test_no_figure_is_left_open(tmp_path):
    plt.close("all")
    write_report(write_tables(tmp_path / "results"))
    assert plt.get_fignums() == []


def test_final_weights_table_matches_the_data(full_run):
    """The table showed the log's last iteration, w(T), as the final weights: its weights are
    the composite's (composites.parquet), its iterations and game values the log's."""
    directory, _ = full_run
    markdown = (directory / "report.md").read_text(encoding="utf-8")
    composition = pd.read_parquet(directory / "composition.parquet")
    composites = pd.read_parquet(directory / "composites.parquet")
    last = composition[(composition["road"] == "fig5") & (composition["iteration"] == 20)]
    logged = last[last["region"] == 3].set_index("primitive")
    played = composites[(composites["road"] == "fig5") & (composites["region"] == 3)]
    played = played.set_index("primitive")["weight"]
    row = next(line for line in markdown.splitlines() if line.startswith("| fig5 | 3 | 20 |"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    first = composition.query("road == 'fig5' and region == 3 and iteration == 1")
    assert cells[3:5] == [
        f"{first['game_value'].iloc[0]:.3f}",
        f"{logged['game_value'].iloc[0]:.3f}",
    ]
    assert cells[5:13] == [f"{played[name]:.3f}" for name in PRIMITIVES]
    assert cells[5:13] != [f"{logged['weight'][name]:.3f}" for name in PRIMITIVES]
    assert cells[13] == played.idxmax()


# --- partial runs ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("missing", "line"),
    [
        ("primitives", "Primitives (primitives.parquet): not in this run."),
        ("composition", "Composition (composition.parquet): not in this run."),
        ("composites", "The composite's weights (composites.parquet): not in this run."),
        ("assessment", "Assessment (assessment.parquet): not in this run."),
        ("mwal", "MWAL's log (mwal.parquet): not in this run."),
        ("run", "Run metadata (run.json): not in this run."),
    ],
)
def test_a_missing_table_is_said_in_one_line(tmp_path, missing, line, figures_not_drawn):
    plt.close("all")
    directory = write_tables(tmp_path / "results", skip=(missing,))
    page = read_page(write_report(directory))
    assert page.heading_texts("h2") == SECTIONS
    assert line in page.all_text()
    assert page.all_text().count("not in this run") == 1
    assert len(page.images) == len(figures_not_drawn) == 8 - LOST.get(missing, 0)
    assert line.replace("(", "(`").replace(")", "`)") in (directory / "report.md").read_text()
    assert plt.get_fignums() == []


def test_a_missing_figure_road_is_said(tmp_path, figures_not_drawn):
    directory = write_tables(tmp_path / "results")
    for name in ("composition", "composites"):
        table = pd.read_parquet(directory / f"{name}.parquet")
        table[table["road"] != "fig5"].to_parquet(directory / f"{name}.parquet")
    page = read_page(write_report(directory))
    assert "Road fig5: not in this run." in page.all_text()
    assert len(page.images) == 6
    assert "Final weights on every composed road" in page.heading_texts("h3")


def test_an_empty_directory_gives_a_report_of_missing_sections(tmp_path):
    page = read_page(write_report(tmp_path))
    assert page.heading_texts("h2") == SECTIONS
    assert page.images == []
    # five tables, and the claims that need them
    assert page.all_text().count("not in this run") == 6
    assert not (tmp_path / "figures").exists()


def test_road_lengths_fall_back_to_the_built_in_roads(tmp_path):
    results = load_results(write_tables(tmp_path / "results", skip=("run",)))
    assert results.run is None
    assert results.road_lengths() == LENGTHS


# --- the run's settings and the composites' modes -------------------------------------------


def with_settings(directory: Path, without: tuple[str, ...] = (), **changes) -> Path:
    """``directory``'s run.json with a run's settings (the quick run's, changed, ``without``
    some)."""
    settings = {**QUICK.as_dict(), **changes}
    run = {**run_metadata(), "settings": {k: v for k, v in settings.items() if k not in without}}
    (directory / "run.json").write_text(json.dumps(run), encoding="utf-8")
    return directory


def with_other_composite(directory: Path, mode: str = "mixture") -> pd.DataFrame:
    """The assessment with a composite of another mode beside the run's, as the pipeline names
    it: ``composite (MODE)``, here deviating half as much as the run's."""
    path = directory / "assessment.parquet"
    table = pd.read_parquet(path)
    other = table[table["policy"] == "composite"].assign(policy=f"composite ({mode})")
    other["deviations_per_step"] /= 2
    table = pd.concat([table, other], ignore_index=True)
    table.to_parquet(path)
    return table


def test_the_settings_are_a_table_by_stage(tmp_path):
    """The run's settings were one raw JSON blob in the metadata table."""
    skip = ("primitives", "composition", "assessment", "mwal")
    directory = with_settings(
        write_tables(tmp_path / "results", skip=skip), nature_learner=None, later_setting=2.5
    )
    write_report(directory)
    table = table_named(directory, "The run's settings")
    assert list(table.columns) == ["stage", "setting", "value"]
    rows = {setting: (stage, value) for stage, setting, value in table.itertuples(index=False)}
    assert rows["seed"] == ("every stage", "0")
    assert rows["demo_games"] == ("demonstrate", "64")
    assert rows["mwal_iterations"] == ("train", "4")
    assert rows["solver"] == ("train", "mc")
    assert rows["compose_iterations"] == ("compose", "100")
    assert rows["nature_learner"] == ("compose", "—")
    assert rows["mode"] == ("compose, assess", "switch")
    assert rows["assess_seeds"] == ("assess", "3")
    assert rows["later_setting"] == ("other", "2.5")  # a setting the report does not know
    assert len(rows) == len(QUICK.as_dict()) + 1
    assert list(dict.fromkeys(table["stage"])) == [
        "every stage",
        "demonstrate",
        "train",
        "compose",
        "compose, assess",
        "assess",
        "other",
    ]
    html = (directory / "report.html").read_text(encoding="utf-8")
    assert "&quot;demo_games&quot;" not in html and '"demo_games"' not in html
    assert "<td>mwal_iterations</td>" in html
    metadata = table_named(directory, "The run's metadata").set_index("key")["value"]
    assert "settings" not in metadata.index and metadata["seed"] == "7"


def test_the_composites_are_named_by_their_mode(tmp_path, figures_not_drawn):
    """The report never said which mode the composite used; beside a composite of the other
    mode, each is named by its mode, and the primitive average leaves both out."""
    directory = write_tables(tmp_path / "results")
    rng = np.random.default_rng(5)
    composition_table(rng, iterations=100).to_parquet(directory / "composition.parquet")
    table = with_other_composite(with_settings(directory, mode="switch", regions="in-context"))
    page = read_page(write_report(directory))
    text = page.all_text()
    assert "The run's composite drives in switch mode (run.json's settings.mode)" in text
    assert "learned where it lies on the road, the regions before it driven by the " in text
    assert "weight of each primitive in the composite (switch mode, the run's)" in text
    assert "game value of the composite (switch mode, the run's)" in text
    assert "as a running mean over 5 iterations (a twentieth of them) centred on each" in text
    assert "The assessment drives 2 composite(s), with the same weights: composite (switch)" in text
    assert "the switch composite (the run's, solid black), the mixture composite (dashed " in text
    assert "the mixture composite's mean is below the primitive average's on" in text
    cells = table_named(directory, "Mean deviations from the paved road per step")
    assert list(cells.columns)[-3:] == [
        "composite (switch)",
        "composite (mixture)",
        "primitive average",
    ]
    road = table[table["road"] == "a"]
    primitives = road[road["policy"].isin(PRIMITIVES)]
    average = primitives.groupby("seed")["deviations_per_step"].mean()
    row = cells.set_index("road").loc["a"]
    assert row["primitive average"] == document.with_ci(*confidence_interval(average))
    mixture = road[road["policy"] == "composite (mixture)"]["deviations_per_step"]
    assert row["composite (mixture)"] == document.with_ci(*confidence_interval(mixture))
    figure = assessment_plot(table, "deviations_per_step", LENGTHS, mode="switch")
    try:
        (legend,) = figure.legends
        assert [t.get_text() for t in legend.get_texts()] == [
            "the panel's primitive",
            "composite (switch)",
            "composite (mixture)",
            "primitive average",
        ]
        lines = panel_lines(figure.axes[0])
        assert lines["composite (switch)"].get_linestyle() == "-"
        assert lines["composite (mixture)"].get_linestyle() == "--"
        assert lines["composite (mixture)"].get_markerfacecolor() == "white"
        expected = primitives.groupby("seed")["deviations_per_step"].mean().mean()
        assert lines["primitive average"].get_ydata()[ROADS.index("a")] == pytest.approx(expected)
    finally:
        plt.close(figure)


def test_with_a_learning_nature_the_report_shows_the_weights_the_composite_plays(
    tmp_path, monkeypatch
):
    """The defect: figures 4(d)/5(d), the final-weights table and the swing and similar claims
    read the log's last iteration, w(T); with a learning nature the composite plays the time
    average of w(1) .. w(T) (composites.parquet), far from it. Each now follows the composites:
    the log's last iteration here leans the other way on every region of fig5."""
    directory = write_tables(tmp_path / "results", skip=("primitives", "assessment", "mwal"))
    composition = pd.read_parquet(directory / "composition.parquet")
    toward_left = np.array([0.05, 0.05, 0.05, 0.3, 0.05, 0.05, 0.4, 0.05])  # R4, R7
    average = composition.groupby(["road", "region", "primitive"], as_index=False)["weight"].mean()
    on_fig5 = average["road"] == "fig5"
    swing = {0: toward_left, 1: toward_left[::-1], 2: toward_left, 3: toward_left[::-1]}
    average.loc[on_fig5, "weight"] = np.concatenate([swing[r] for r in range(4)])
    average.to_parquet(directory / "composites.parquet")
    last = composition["iteration"] == composition["iteration"].max()
    wrong = {region: weights[::-1] for region, weights in swing.items()}
    for region, weights in wrong.items():
        rows = last & (composition["road"] == "fig5") & (composition["region"] == region)
        composition.loc[rows, "weight"] = weights
    composition.to_parquet(directory / "composition.parquet")
    with_settings(directory, nature_learner="mw")
    drawn = {}

    def weights_plot_seen(table, road):
        ax = weights_plot(table, road)
        drawn[road] = bar_heights(ax)
        return ax

    monkeypatch.setattr(reproduce, "weights_plot", weights_plot_seen)
    page = read_page(write_report(directory))
    for road in ("fig4", "fig5"):
        assert np.allclose(drawn[road], sorted(average.loc[average["road"] == road, "weight"]))
    text = page.all_text()
    assert (
        "the weights it plays (composites.parquet): the time average (1/T) sum_t w(t), nature "
        "learning with mw." in text
    )
    assert "at the final iteration." not in text
    table = table_named(directory, "Per road and region:").set_index(["road", "region"])
    for region, weights in swing.items():
        assert table.loc[("fig5", str(region)), PRIMITIVES].tolist() == [
            f"{w:.3f}" for w in weights
        ]
        assert table.loc[("fig5", str(region)), "largest weight"] == PRIMITIVES[np.argmax(weights)]
    claims = table_named(directory, "Every check:").set_index("where")
    swings = claims[claims["claim"].str.contains("leans on")]
    assert len(swings) == 4 and (swings["estimate"].astype(float) > 0).all()
    assert swings.loc["fig5 region 0", "measured"] == "weight on R4, R7 0.700, on R5, R8 0.100"
    similar = claims[claims["claim"].str.startswith("regions of the same shape")]
    # the composites' same-shape regions are equal (0), their different-shape ones 0.6 apart
    assert similar.loc["fig5 regions 0 and 2", "measured"].startswith("total variation 0.000 ")
    assert similar.loc["fig5 regions 0 and 2", "estimate"] == "0.6000"


def test_a_run_with_one_composite_says_only_its_mode(tmp_path, figures_not_drawn):
    directory = write_tables(tmp_path / "results", skip=("primitives", "mwal"))
    # a run from before the regions setting composed every region alone
    text = read_page(write_report(with_settings(directory, without=("regions",)))).all_text()
    assert "learned on the region alone, as a road of its own" in text
    directory = with_settings(directory, mode="mixture", regions="isolated")
    text = read_page(write_report(directory)).all_text()
    assert "The run's composite drives in mixture mode" in text
    assert "learned on the region alone, as a road of its own" in text
    assert "The assessment drives 1 composite(s): composite (mixture) (the run's: in each" in text
    assert "switch" not in text
    columns = table_named(directory, "Mean collisions per step").columns
    assert "composite (mixture)" in columns and "composite" not in columns


def test_a_run_that_records_no_mode_says_so(full_run):
    directory, path = full_run
    text = read_page(path).all_text()
    assert "does not record the composite's mode (no settings)" in text
    assert "composite (the run's; the run does not record its mode)" in text
    assert "composite" in table_named(directory, "Mean collisions per step").columns


def test_the_mwal_caption_states_the_scale_and_the_spread(full_run):
    directory, path = full_run
    spread = plots.mwal_spread(pd.read_parquet(directory / "mwal.parquet"))
    text = read_page(path).all_text()
    assert "on the left on the game's whole scale, [0, 1]; on the right zoomed in" in text
    assert f"after iteration 7.5) every primitive's value lies in [{spread.low:.4f}, " in text
    assert f"is {spread.spread:.1e}, and the grey band is 1/2 ± twice that." in text


# --- bad input -------------------------------------------------------------------------------


def test_a_directory_that_does_not_exist(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(ReportError, match=r"nowhere.*does not exist"):
        write_report(missing)
    assert not missing.exists()


@pytest.mark.parametrize("name", ["primitives", "composition", "composites", "assessment", "mwal"])
def test_a_corrupt_parquet_file_names_the_file(tmp_path, name):
    directory = write_tables(tmp_path / "results")
    garbage = np.random.default_rng(3).bytes(300)
    (directory / f"{name}.parquet").write_bytes(b"not parquet " + garbage)
    with pytest.raises(ReportError, match=rf"{name}\.parquet: not a readable Parquet file"):
        write_report(directory)
    assert not (directory / "report.html").exists()
    assert not list(directory.glob(".*tmp"))


@pytest.mark.parametrize(
    ("name", "column"),
    [
        ("primitives", "lane_use"),
        ("primitives", "collisions_per_step"),
        ("composition", "game_value"),
        ("composition", "region"),
        ("composites", "weight"),
        ("assessment", "deviations_per_step"),
        ("assessment", "seed"),
        ("mwal", "value"),
        ("mwal", "mu_expert"),
    ],
)
def test_a_missing_column_names_the_file_and_the_column(tmp_path, name, column):
    directory = write_tables(tmp_path / "results")
    path = directory / f"{name}.parquet"
    pd.read_parquet(path).drop(columns=column).to_parquet(path)
    with pytest.raises(ReportError, match=rf"{name}\.parquet: lacks .*'{column}'"):
        write_report(directory)


def test_a_column_of_the_wrong_kind_is_refused(tmp_path):
    directory = write_tables(tmp_path / "results")
    path = directory / "primitives.parquet"
    table = pd.read_parquet(path)
    table.assign(lane=table["lane"].map(lambda lane: f"lane {lane}")).to_parquet(path)
    with pytest.raises(ReportError, match=r"primitives\.parquet: column 'lane' should hold int"):
        write_report(directory)


def test_composites_of_other_regions_than_the_log_are_refused(tmp_path):
    """The final-weights table joins each region's log to the weights its composite plays; a
    region in one table only is refused, naming composites.parquet and the region."""
    directory = write_tables(tmp_path / "results")
    path = directory / "composites.parquet"
    table = pd.read_parquet(path)
    table.assign(
        region=table["region"].where(table["road"] != "fig4", table["region"] + 1)
    ).to_parquet(path)
    with pytest.raises(
        ReportError,
        match=r"composites\.parquet: its roads and regions are not those of "
        r"composition\.parquet \(fig4 region 3 only in composites\.parquet; fig4 region 0 only "
        r"in composition\.parquet\)",
    ):
        write_report(directory)


def test_a_repeated_key_is_refused(tmp_path):
    directory = write_tables(tmp_path / "results")
    path = directory / "assessment.parquet"
    table = pd.read_parquet(path)
    pd.concat([table, table.iloc[:1]]).to_parquet(path)
    with pytest.raises(ReportError, match=r"assessment\.parquet: 1 row\(s\) repeat a key"):
        write_report(directory)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("{not json", "not a readable JSON file"),
        ("[1, 2]", "should hold a JSON object"),
        ('{"seed": 1}', "lacks the key"),
        (
            json.dumps({**run_metadata(), "settings": {"mode": "blend"}}),
            r"the composite's mode \(settings 'mode'\) should be one of switch, mixture, not "
            "'blend'",
        ),
        (
            json.dumps({**run_metadata(), "settings": [1]}),
            r"'settings' should map names to values, not \[1\]",
        ),
    ],
)
def test_a_bad_run_json_names_the_file(tmp_path, text, problem):
    directory = write_tables(tmp_path / "results")
    (directory / "run.json").write_text(text, encoding="utf-8")
    with pytest.raises(ReportError, match=rf"run\.json: {problem}"):
        write_report(directory)


def test_report_error_is_a_value_error_and_a_nature_game_error():
    from nature_game.base.errors import NatureGameError

    assert issubclass(ReportError, ValueError) and issubclass(ReportError, NatureGameError)


def test_a_failed_write_keeps_the_previous_report(tmp_path, monkeypatch, figures_not_drawn):
    directory = write_tables(tmp_path / "results", skip=("assessment", "composition"))
    previous = "<!DOCTYPE html><p>the previous report</p>"
    (directory / "report.html").write_text(previous, encoding="utf-8")

    def fail(blocks):
        raise RuntimeError("rendering failed")

    monkeypatch.setattr(document, "render_html", fail)
    with pytest.raises(RuntimeError, match="rendering failed"):
        write_report(directory)
    assert (directory / "report.html").read_text(encoding="utf-8") == previous
    assert not list(directory.glob(".*tmp"))
    assert plt.get_fignums() == []


def test_an_interrupted_write_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "report.html"
    target.write_bytes(b"old")
    with pytest.raises(TypeError):
        document.write_atomic(target, "text, not bytes")  # the write itself fails
    assert target.read_bytes() == b"old"
    assert [path.name for path in tmp_path.iterdir()] == ["report.html"]


def test_the_html_escapes_the_data(tmp_path):
    directory = write_tables(tmp_path / "results", skip=("primitives", "assessment", "mwal"))
    for name in ("composition", "composites"):
        path = directory / f"{name}.parquet"
        table = pd.read_parquet(path)
        table.assign(road=table["road"].replace({"a": "<b>bold</b>"})).to_parquet(path)
    text = write_report(directory).read_text(encoding="utf-8")
    assert "<b>bold</b>" not in text
    assert "&lt;b&gt;bold&lt;/b&gt;" in text


# --- the figures -----------------------------------------------------------------------------


def test_assessment_plot_orders_the_roads_by_length(rng):
    table = assessment_table(rng).query("road in ['a', 'b', 'c', 'd', 'e']")
    lengths = {"a": 30, "b": 10, "c": 20, "d": 10}  # e has none: it comes last
    figure = assessment_plot(table, "deviations_per_step", lengths)
    try:
        for ax in figure.axes:
            assert [label.get_text() for label in ax.get_xticklabels()] == list("bdcae")
            assert list(ax.get_xticks()) == [0, 1, 2, 3, 4]
        assert figure.get_supxlabel() == "road (sorted by increasing length)"
    finally:
        plt.close(figure)


def panel_lines(ax) -> dict:
    """The line of every series in a panel of assessment_plot, by its label."""
    return {container.get_label(): container.lines[0] for container in ax.containers}


def test_assessment_plot_gives_each_primitive_its_own_panel(rng):
    """Ten series on one axes hid each other (figure 8): each primitive now has a panel, where
    it is drawn beside the composite and the primitive average only."""
    table = assessment_table(rng)
    figure = assessment_plot(table, "collisions_per_step", LENGTHS)
    try:
        assert [ax.get_title() for ax in figure.axes] == [
            f"{name} ({'broad' if name in {'R1', 'R2', 'R4', 'R5'} else 'narrow'} basis road)"
            for name in PRIMITIVES
        ]
        primitives = table[table["policy"] != "composite"]
        expected = (
            primitives.groupby(["road", "seed"])["collisions_per_step"]
            .mean()
            .groupby("road")
            .mean()
        )
        for name, ax in zip(PRIMITIVES, figure.axes, strict=True):
            lines = panel_lines(ax)
            assert list(lines) == [name, "composite", "primitive average"]
            means = table[table["policy"] == name].groupby("road")["collisions_per_step"].mean()
            assert np.allclose(lines[name].get_ydata(), means.loc[ROADS])
            # the primitive average: mean over the primitives per road and seed, then seeds
            assert np.allclose(lines["primitive average"].get_ydata(), expected.loc[ROADS])
            composite = lines["composite"]
            assert composite.get_color() == "black" and composite.get_linestyle() == "-"
            # the x positions follow the road order, dodged by one fixed offset
            offsets = composite.get_xdata() - np.arange(len(ROADS))
            assert np.allclose(offsets, offsets[0]) and abs(offsets[0]) < 0.5
        (legend,) = figure.legends
        labels = [text.get_text() for text in legend.get_texts()]
        assert labels == ["the panel's primitive", "composite", "primitive average"]
        assert len({ax.get_ylim() for ax in figure.axes}) == 1  # one scale for every panel
    finally:
        plt.close(figure)


def window_boxes(figure) -> tuple[list, list]:
    """The display boxes of the figure's legends and of its axes' data areas, once drawn."""
    figure.canvas.draw()
    legends = [*figure.legends, *(ax.get_legend() for ax in figure.axes if ax.get_legend())]
    return [legend.get_window_extent() for legend in legends], [
        ax.get_window_extent() for ax in figure.axes
    ]


@pytest.mark.parametrize(
    "draw",
    [
        lambda rng: game_value_plot(composition_table(rng), "fig5").figure,
        lambda rng: weights_plot(composites_table(rng), "fig5").figure,
        lambda rng: assessment_plot(assessment_table(rng), "deviations_per_step", LENGTHS),
        lambda rng: mwal_plot(mwal_table(rng)),
    ],
    ids=["game value", "weights", "assessment", "mwal"],
)
def test_legends_lie_off_the_data(rng, draw):
    """The legend of figure 5(b) sat over its four noisy series: no legend covers an axes."""
    figure = draw(rng)
    try:
        legends, areas = window_boxes(figure)
        assert legends
        for legend in legends:
            for area in areas:
                assert not legend.overlaps(area), (legend, area)
    finally:
        plt.close(figure)


def test_assessment_error_bars_are_t_intervals_over_seeds(rng):
    table = assessment_table(rng, seeds=4)
    figure = assessment_plot(table, "deviations_per_step", LENGTHS)
    ax = figure.axes[0]
    try:
        container = next(c for c in ax.containers if c.get_label() == "composite")
        segments = container.lines[2][0].get_segments()
        values = table[(table["policy"] == "composite") & (table["road"] == "a")]
        mean, half = confidence_interval(values["deviations_per_step"])
        (x0, low), (x1, high) = segments[0]
        assert x0 == x1
        assert low == pytest.approx(mean - half) and high == pytest.approx(mean + half)
    finally:
        plt.close(figure)


def test_assessment_summary_with_one_seed_has_no_half_width(rng):
    summary = assessment_summary(assessment_table(rng, seeds=1), "deviations_per_step")
    assert summary["half_width"].isna().all()
    assert set(summary["seeds"]) == {1}
    plt.close(assessment_plot(assessment_table(rng, seeds=1), "deviations_per_step", LENGTHS))


def test_assessment_plot_refuses_an_unknown_metric(rng):
    with pytest.raises(ValueError, match="unknown metric 'reward'"):
        assessment_plot(assessment_table(rng), "reward", LENGTHS)
    assert plt.get_fignums() == []


def test_lane_use_plot_has_one_panel_per_primitive_in_order(rng):
    table = primitives_table(rng)
    grid = lane_use_plot(table)
    try:
        titles = [ax.get_title() for ax in grid.axes.flat]
        assert [title.split(":")[0] for title in titles] == PRIMITIVES
        r3 = table[(table["primitive"] == "R3")].groupby("driver")["collisions_per_step"].first()
        assert f"expert {r3['expert']:.3f}" in titles[2]
        assert f"apprentice {r3['apprentice']:.3f}" in titles[2]
        bars = [patch for patch in grid.axes.flat[2].patches if patch.get_width() > 0]
        heights = sorted(patch.get_height() for patch in bars)
        assert np.allclose(heights, sorted(table.loc[table["primitive"] == "R3", "lane_use"]))
        labels = [text.get_text() for text in grid.legend.get_texts()]
        assert labels == ["expert", "apprentice"]
    finally:
        plt.close(grid.figure)


def test_game_value_plot_draws_one_line_per_region(rng):
    table = composition_table(rng)
    ax = game_value_plot(table, "fig5")
    try:
        lines = [line for line in ax.get_lines() if len(line.get_xdata()) == 20]
        assert len(lines) == 4
        legend = [text.get_text() for text in ax.get_legend().get_texts()]
        assert legend == ["0", "1", "2", "3"]
        region0 = table[(table["road"] == "fig5") & (table["region"] == 0)]
        expected = region0.drop_duplicates("iteration").sort_values("iteration")["game_value"]
        assert np.allclose(lines[0].get_ydata(), expected)
    finally:
        plt.close(ax.figure)


def test_game_value_plot_draws_a_running_mean_with_its_band(rng):
    """Figure 5(b) was four overlapping raw series, a band of noise: each region is now its
    running mean over a twentieth of the iterations, shaded with the mean's t interval."""
    table = composition_table(rng, iterations=200)
    ax = game_value_plot(table, "fig5")
    try:
        assert "running mean of 10 iterations" in ax.get_title()
        assert plots.game_value_window(table, "fig5") == plots.running_window(200) == 10
        lines = [line for line in ax.get_lines() if len(line.get_xdata()) == 200]
        assert len(lines) == 4
        region1 = table[(table["road"] == "fig5") & (table["region"] == 1)]
        values = region1.drop_duplicates("iteration").sort_values("iteration")["game_value"]
        values = values.to_numpy()
        # iteration 100 (index 99): the centred window holds iterations 95 .. 104
        window = values[94:104]
        assert lines[1].get_ydata()[99] == pytest.approx(window.mean())
        # the ends average fewer iterations, never under half the window and one: 1 .. 5
        assert lines[1].get_ydata()[0] == pytest.approx(values[:5].mean())
        band = ax.collections[1].get_paths()[0].vertices  # region 1's, after region 0's
        mean, half = confidence_interval(window)
        at_100 = sorted(y for x, y in band if x == 100)
        assert (at_100[0], at_100[-1]) == pytest.approx((mean - half, mean + half))
    finally:
        plt.close(ax.figure)


def test_game_value_plot_refuses_a_bad_window(rng):
    with pytest.raises(ParameterError, match="the running mean's window must be a positive"):
        game_value_plot(composition_table(rng), "fig5", window=0)
    assert plt.get_fignums() == []


def test_game_value_plot_refuses_an_unknown_road(rng):
    with pytest.raises(ValueError, match=r"road 'fig9' is not in the composition table"):
        game_value_plot(composition_table(rng), "fig9")


def bar_heights(ax) -> list[float]:
    heights = sorted(patch.get_height() for patch in ax.patches if patch.get_width() > 0)
    return [height for height in heights if height > 0]


def test_weights_plot_draws_the_composites_weights(rng):
    table = composites_table(rng)
    ax = weights_plot(table, "fig4")
    try:
        assert np.allclose(bar_heights(ax), sorted(table.loc[table["road"] == "fig4", "weight"]))
        assert [label.get_text() for label in ax.get_xticklabels()] == PRIMITIVES
        assert ax.get_title() == "Road fig4: the composite's weights (after figures 4d/5d)"
    finally:
        plt.close(ax.figure)


def test_weights_plot_refuses_a_road_it_lacks(rng):
    with pytest.raises(ValueError, match=r"road 'fig9' is not in the composites' table"):
        weights_plot(composites_table(rng), "fig9")


def test_mwal_plot_draws_one_line_per_primitive(rng):
    figure = mwal_plot(mwal_table(rng))
    try:
        for ax in figure.axes:
            lines = [line for line in ax.get_lines() if len(line.get_xdata()) == 15]
            assert len(lines) == 8
            assert np.allclose(lines[0].get_ydata(), [1 - 1 / (t + 1) for t in range(1, 16)])
    finally:
        plt.close(figure)


def settled_mwal_log() -> pd.DataFrame:
    """MWAL's log as a run gives it: a dip, then values a few ten-thousandths from 1/2."""
    rng = np.random.default_rng(30)
    rows = []
    for k, primitive in enumerate(PRIMITIVES):
        for iteration in range(1, 31):
            dip = -0.002 * np.exp(-((iteration - 3) ** 2) / 2)
            value = 0.5 + 0.0001 * (k - 4) + dip + rng.normal(0, 0.00005)
            rows.append((primitive, iteration, value))
    return pd.DataFrame(rows, columns=["primitive", "iteration", "value"])


def test_mwal_spread_is_the_pooled_deviation_of_the_later_half():
    log = pd.DataFrame(
        {
            "primitive": ["R1"] * 4 + ["R2"] * 4,
            "iteration": [1, 2, 3, 4] * 2,
            "value": [0.1, 0.2, 0.50, 0.52, 0.9, 0.8, 0.49, 0.47],
        }
    )
    spread = plots.mwal_spread(log)
    # iterations 3 and 4 of each: deviations +-0.01 about 0.51 and 0.48, two degrees of freedom
    assert spread.after == 2.0
    assert spread.spread == pytest.approx(math.sqrt(4 * 0.01**2 / 2))
    assert (spread.low, spread.high) == (0.47, 0.52)
    assert spread.distance == pytest.approx(0.03)
    single = plots.mwal_spread(log[log["iteration"] == 1])
    assert math.isnan(single.spread) and single.low == 0.1


def test_mwal_plot_shows_the_whole_scale_and_the_noise_band():
    """The convergence axis spanned 0.4975 .. 0.5005, so flat noise looked like dynamics: one
    panel spans the game's whole scale, and the zoomed one holds 1/2 and the noise band."""
    log = settled_mwal_log()
    spread = plots.mwal_spread(log)
    figure = mwal_plot(log)
    try:
        whole, zoom = figure.axes
        assert whole.get_ylim() == (0.0, 1.0)
        low, high = zoom.get_ylim()
        band = 2 * spread.spread
        assert low <= min(log["value"].min(), 0.5 - band) and high >= 0.5 + band
        (span,) = [patch for patch in zoom.patches if patch.get_label().startswith("1/2 ±")]
        ys = span.get_path().transformed(span.get_patch_transform()).vertices[:, 1]
        assert (ys.min(), ys.max()) == pytest.approx((0.5 - band, 0.5 + band))
        for ax in figure.axes:
            dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
            assert [set(line.get_ydata()) for line in dashed] == [{0.5}]
    finally:
        plt.close(figure)


def test_plots_refuse_a_missing_column(rng):
    with pytest.raises(ValueError, match="lacks the column"):
        mwal_plot(mwal_table(rng).drop(columns="value"))
    assert plt.get_fignums() == []


# --- confidence intervals ---------------------------------------------------------------------


def test_confidence_interval_known_answer():
    mean, half = confidence_interval([1, 2, 3])
    assert mean == 2.0
    assert half == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    assert half == pytest.approx(2.484, abs=5e-4)
    _, half99 = confidence_interval([1, 2, 3], level=0.99)
    assert half99 == pytest.approx(9.924843 / math.sqrt(3), rel=1e-6)


def test_confidence_interval_of_one_value_has_an_undefined_half_width():
    mean, half = confidence_interval([0.25])
    assert mean == 0.25 and math.isnan(half)


def test_confidence_interval_of_a_constant_sample_is_zero_wide():
    assert confidence_interval(np.full(5, 0.5)) == (0.5, 0.0)


@pytest.mark.parametrize("level", [0.0, 1.0, 1.5, -0.1])
def test_confidence_interval_refuses_a_bad_level(level):
    with pytest.raises(ValueError, match="confidence level"):
        confidence_interval([1, 2], level=level)


def test_confidence_interval_refuses_an_empty_sample():
    with pytest.raises(ValueError, match="at least one value"):
        confidence_interval([])


@pytest.mark.parametrize(
    ("p", "df", "expected"),
    [
        (0.975, 1, 12.706205),
        (0.975, 2, 4.302653),
        (0.975, 10, 2.228139),
        (0.975, 30, 2.042272),
        (0.995, 4, 4.604095),
        (0.95, 5, 2.015048),
        (0.975, 1e7, 1.959964),
        (0.025, 10, -2.228139),
        (0.5, 3, 0.0),
    ],
)
def test_t_quantile_matches_the_tables(p, df, expected):
    # published tables of Student's t (e.g. NIST/SEMATECH e-Handbook, table 1.4.7.2)
    assert plots.t_quantile(p, df) == pytest.approx(expected, abs=2e-6)


# --- the package -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["analysis.reports.plots", "analysis.reports.reproduce"])
def test_module_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_the_package_reexports_and_loads_matplotlib_lazily():
    code = (
        "import sys, analysis\n"
        "assert 'matplotlib' not in sys.modules\n"
        "from analysis import write_report, confidence_interval, ReportError\n"
        "import matplotlib\n"
        "assert matplotlib.get_backend().lower() == 'agg'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    import analysis

    assert analysis.write_report is write_report
    assert analysis.confidence_interval is confidence_interval
    with pytest.raises(AttributeError):
        _ = analysis.no_such_name


# --- the paper's claims --------------------------------------------------------------------------


def test_claims_on_tables_built_to_hold_or_fail(tmp_path):
    from analysis.reports.claims import check_claims

    directory = write_tables(tmp_path / "results")
    results = load_results(directory)
    claims = check_claims(
        {
            "primitives": results.primitives,
            "composition": results.composition,
            "composites": results.composites,
            "assessment": results.assessment,
        }
    )
    assert list(claims.columns[:5]) == ["figure", "claim", "where", "held", "measured"]
    assert set(claims["figure"]) >= {"3", "7", "8"}
    # make the composite the worst policy on every road: figure 7's claim must fail everywhere
    assessment = results.assessment.copy()
    worst = assessment["deviations_per_step"].max() + 0.1
    assessment.loc[assessment["policy"] == "composite", "deviations_per_step"] = worst
    failing = check_claims({"assessment": assessment})
    below = failing[failing["claim"].str.startswith("the composite deviates less")]
    assert len(below) == assessment["road"].nunique() and not below["held"].any()
    assert set(below["verdict"]) == {"fails"}
    # and the best on every road: it must hold everywhere
    assessment.loc[assessment["policy"] == "composite", "deviations_per_step"] = 0.0
    holding = check_claims({"assessment": assessment})
    below = holding[holding["claim"].str.startswith("the composite deviates less")]
    assert below["held"].all() and set(below["verdict"]) == {"holds"}


def test_claims_leave_out_what_partial_tables_cannot_speak_to():
    """A composition of fig4 with two regions, a library without R4, an assessment without
    R8: each claim that needs the missing part is left out (it was a KeyError in the report),
    and the others are checked as before."""
    from analysis.reports.claims import check_claims

    names = ["R1", "R2", "R3", "R5", "R6", "R7", "R8"]  # no R4
    rows = [
        (road, region, iteration, name, weight, 0.1 * iteration)
        for road, regions in (("fig4", 2), ("fig5", 4))
        for region in range(regions)
        for iteration in (1, 2)
        for name, weight in zip(names, np.full(len(names), 1 / len(names)), strict=True)
    ]
    composition = pd.DataFrame(
        rows, columns=["road", "region", "iteration", "primitive", "weight", "game_value"]
    )
    assessment = pd.DataFrame(
        [
            (road, policy, seed, 0.1 + 0.01 * seed, 0.01)
            for road in ("a", "j")
            for policy in ["composite", *names[:-1]]
            for seed in range(2)
        ],
        columns=["road", "policy", "seed", "deviations_per_step", "collisions_per_step"],
    )
    composites = composition[composition["iteration"] == 2].drop(
        columns=["iteration", "game_value"]
    )
    claims = check_claims(
        {"composition": composition, "composites": composites, "assessment": assessment}
    )
    where = set(claims["where"])
    # fig4: only regions 0 and 1, so its similarity claim (regions 0 and 2) is left out
    assert "fig4 region 1" in where and not any(w.startswith("fig4 regions") for w in where)
    # fig5: all four regions; its similarity is checked, its swings (which need R4) are not
    assert {"fig5 regions 0 and 2", "fig5 regions 1 and 3"} <= where
    assert not claims["claim"].str.contains("leans on").any()
    # figure 7 needs the composite and some primitives: checked; figure 8 needs R8: left out
    assert set(claims["figure"]) == {"4", "5", "7"}
    assert len(claims[claims["figure"] == "7"]) == 3  # a, j, and j among the long roads


def test_a_learning_natures_weights_are_drawn_and_a_fixed_nature_needs_none(tmp_path, monkeypatch):
    # nature's log (composition_nature.parquet): its time-averaged weights per region
    directory = write_tables(tmp_path / "results", skip=("primitives", "assessment", "mwal"))
    rows = []
    for region in range(3):
        for iteration in range(1, 11):
            lean = np.array([0.1, 0.2, 0.7]) if iteration % 2 else np.array([0.3, 0.4, 0.3])
            names = ["two_cars+fixed", "two_cars+pothole", "none+narrowing"]
            for name, w in zip(names, lean, strict=True):
                rows.append(("fig4", region, iteration, name, float(w), 0.5))
    columns = ["road", "region", "iteration", "strategy", "weight", "game_value"]
    pd.DataFrame(rows, columns=columns).to_parquet(directory / "composition_nature.parquet")
    drawn = {}

    def seen(table, road):
        ax = plots.nature_weights_plot(table, road)
        drawn[road] = (bar_heights(ax), [t.get_text() for t in ax.get_xticklabels()])
        return ax

    monkeypatch.setattr(reproduce, "nature_weights_plot", seen)
    page = read_page(write_report(directory))
    heights, names = drawn["fig4"]
    assert list(drawn) == ["fig4"]  # only the roads nature learned on
    assert names == ["none+narrowing", "two_cars+fixed", "two_cars+pothole"]
    np.testing.assert_allclose(heights, sorted([0.5, 0.2, 0.3] * 3))  # the time averages
    assert "Nature's weights in each region of road fig4" in page.all_text()
    (directory / "composition_nature.parquet").unlink()
    text = read_page(write_report(directory)).all_text()
    assert "Nature's weights" not in text and "composition_nature" not in text


def test_the_exploitability_table_shows_each_policys_difference(tmp_path, figures_not_drawn):
    directory = write_tables(tmp_path / "results", skip=("primitives", "mwal"))
    rows = [
        ("a", policy, budget, 0.9, -0.1, -0.1 - gap, gap, 1e-7, gap, high)
        for policy, gap, high in (
            ("R1", 0.25, 0.25),
            ("expert", 0.0625, 0.0625),
            ("composite (switch)", 0.125, 0.1875),  # bracketed: what it does depends on a draw
        )
        for budget in (0.5, 1.0)
    ]
    columns = list(EXPLOITABILITY_COLUMNS)
    table = pd.DataFrame(rows, columns=columns)
    table.to_parquet(directory / "exploitability.parquet")
    markdown = (write_report(directory).with_suffix(".md")).read_text(encoding="utf-8")
    assert "Exploitability per road and budget" in markdown
    assert "| a | 0.5000 | 0.2500 | 0.1250 to 0.1875 | 0.0625 |" in markdown
    # a table written before the bracket: the numbers alone
    table.drop(columns=["exploitability_low", "exploitability_high"]).to_parquet(
        directory / "exploitability.parquet"
    )
    markdown = (write_report(directory).with_suffix(".md")).read_text(encoding="utf-8")
    assert "| a | 0.5000 | 0.2500 | 0.1250 | 0.0625 |" in markdown
    (directory / "exploitability.parquet").unlink()
    markdown = (write_report(directory).with_suffix(".md")).read_text(encoding="utf-8")
    assert "Exploitability" not in markdown and "exploitability.parquet" not in markdown
