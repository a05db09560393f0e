"""The main job: ``bldcsim run`` on the paper preset writes the comparison and its report."""

import json
from html.parser import HTMLParser

import pytest

from bldcsim.analysis.report import format_value
from bldcsim.cli import main

PAPER_FIGURES = ("fig08_emf_q", "fig09_emf_d", "fig10_parameters", "fig11_torque",
                 "fig12_speed")


class _Collector(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: list[dict[str, str]] = []
        self.tables = 0
        self.cells: list[str] = []
        self._in_cell = False

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs))
        elif tag == "table":
            self.tables += 1
        elif tag == "td":
            self._in_cell = True
            self.cells.append("")

    def handle_endtag(self, tag):
        if tag == "td":
            self._in_cell = False

    def handle_data(self, data):
        if self._in_cell:
            self.cells[-1] += data


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "run"
    assert main(["run", "--out", str(out), "--quiet"]) == 0
    return out


def test_both_cases_and_every_paper_figure(paper_run):
    metrics = json.loads((paper_run / "metrics.json").read_text())
    assert set(metrics["cases"]) == {"pi", "mmras"}
    for stem in PAPER_FIGURES + ("zoom_load_step", "zoom_startup", "observer_error"):
        assert (paper_run / "figures" / f"{stem}.png").stat().st_size > 10_000


def test_report_embeds_the_figures_and_the_numbers_of_metrics_json(paper_run):
    document = (paper_run / "report.html").read_text()
    parser = _Collector()
    parser.feed(document)
    figures = list((paper_run / "figures").glob("*.png"))
    assert len(parser.images) == len(figures)
    assert all(image["src"].startswith("data:image/png;base64,") for image in parser.images)
    captions = " ".join(image["alt"] for image in parser.images)
    for number in ("Fig. 8", "Fig. 9", "Fig. 10", "Fig. 11", "Fig. 12"):
        assert number in captions
    assert parser.tables >= 2  # metrics side by side, and the criteria
    assert "http://" not in document and "https://" not in document
    metrics = json.loads((paper_run / "metrics.json").read_text())
    cells = set(parser.cells)
    for case_metrics in metrics["cases"].values():
        for name in ("overshoot_pct", "final_speed_rpm", "load_dip_pct", "emf_rms_error_pct",
                     "inertia_error_pct", "speed_est_rms_error_rpm"):
            assert format_value(case_metrics[name]) in cells, name
    assert cells >= {"PASS"}
    assert "FAIL" not in cells  # every criterion of Validation, "The paper's figures", is met
