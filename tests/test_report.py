"""The HTML report and the figures it embeds."""

import base64
import math
import os
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bldcsim.analysis.figures import (
    MAX_POINTS,
    backemf_figure,
    commutation_figure,
    currents_figure,
    save_figures,
    speed_figure,
    torque_figure,
)
from bldcsim.analysis.metric_names import METRIC_TITLES, SUFFIX_UNITS, title_of, unit_of
from bldcsim.analysis.metrics import METRIC_NAMES, ScenarioTiming
from bldcsim.analysis.observer_metrics import OBSERVER_METRIC_NAMES
from bldcsim.analysis.power_metrics import POWER_METRIC_NAMES
from bldcsim.analysis.report import (
    Criterion,
    final_speed_reference,
    format_value,
    speed_sentence,
    write_report,
)

DT = 2e-5
RPM = 1500.0
KE = 0.4
VDC = 300.0
TIMING = ScenarioTiming(0.0, 0.0, RPM, 0.1)

METRICS = {
    "pi": {
        "overshoot_pct": 1.4213,
        "rise_time_s": 0.0641234,
        "final_speed_rpm": 1500.27,
        "load_dip_pct": math.nan,
        "switching_frequency_hz": 8123.4,
        "torque_ripple_pp_nm": 0.000123,
    },
    "mmras": {
        "overshoot_pct": 0.0,
        "rise_time_s": 0.13,
        "final_speed_rpm": -1499.5,
        "load_dip_pct": 2.2,
        "switching_frequency_hz": 7999.0,
        "torque_ripple_pp_nm": 0.58,
    },
}

CRITERIA = (
    Criterion("mmras", "overshoot", "overshoot_pct", "<= 0.5 %", True, 0.0),
    Criterion("pi", "overshoot", "overshoot_pct", "<= 0.5 %", False, 1.4213),
)

SETTINGS = '[reference]\nname = "a < b & <script>alert(1)</script>"\nspeed_rpm = 1500.0\n'


def trapezoid(theta):
    """Trapezoidal shape with 120° flat tops, 1 on [π/6, 5π/6)."""
    knots = np.array([0.0, 1.0, 5.0, 7.0, 11.0, 12.0]) * np.pi / 6.0
    return np.interp(np.mod(theta, 2 * np.pi), knots, [0.0, 1.0, 1.0, -1.0, -1.0, 0.0])


def drive_frame(duration=0.2):
    """A steady 120° conduction run at 1500 rpm with a torque ripple alternating every sample."""
    t = np.arange(0.0, duration, DT)
    omega = RPM * 2 * np.pi / 60.0
    theta = np.mod(omega * t, 2 * np.pi)
    shapes = [trapezoid(theta - k * 2 * np.pi / 3) for k in range(3)]
    columns = {"t": t, "theta_e": theta}
    for phase, f in zip("abc", shapes, strict=True):
        current = np.where(np.abs(f) == 1.0, 4.0 * f, 0.0)
        columns[f"e_{phase}"] = KE * omega * f
        columns[f"i_{phase}"] = current
        columns[f"v_{phase}"] = np.where(
            current > 0, VDC, np.where(current < 0, 0.0, KE * omega * f + VDC / 2)
        )
    e = [columns[f"e_{phase}"] for phase in "abc"]
    columns["e_alpha"] = (2 * e[0] - e[1] - e[2]) / 3.0
    columns["e_beta"] = (e[1] - e[2]) / np.sqrt(3.0)
    columns["sector"] = 1 + (np.floor(np.mod(theta - 5 * np.pi / 6, 2 * np.pi) / (np.pi / 3)))
    columns["sector"] = columns["sector"].astype(int)
    ripple = 0.25 * (-1.0) ** np.arange(t.size)
    load = np.where(t >= TIMING.load_step_time_s, 3.0, 0.0)
    columns |= {
        "speed_rpm": RPM + 2.0 * np.sin(40 * t),
        "speed_ref_rpm": np.full_like(t, RPM),
        "torque": 3.2 + ripple,
        "torque_est": 3.2 + 0.9 * ripple,
        "torque_ref": np.full_like(t, 3.2),
        "load_torque": load,
        "switch_events": np.arange(t.size) // 3,
    }
    return pd.DataFrame(columns)


@pytest.fixture(scope="module")
def frame():
    return drive_frame()


@pytest.fixture(scope="module")
def figure_files(frame, tmp_path_factory):
    figs = {
        "speed": speed_figure({"pi": frame, "mmras": frame.assign(speed_rpm=frame.speed_rpm - 5)}),
        "torque": torque_figure(frame),
        "currents": currents_figure(frame),
        "backemf": backemf_figure(frame),
        "commutation": commutation_figure(frame, TIMING),
    }
    paths = save_figures(figs, tmp_path_factory.mktemp("figures"))
    return dict(zip(figs, paths, strict=True))


class ReportParser(HTMLParser):
    """Collects images, tables (as rows of cell texts), preformatted text and resource links."""

    def __init__(self):
        super().__init__()
        self.images, self.tables, self.pre, self.links, self.tags = [], [], [], [], []
        self._cell = None
        self._in_pre = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append(tag)
        self.links += [attrs[key] for key in ("src", "href") if key in attrs]
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "pre":
            self._in_pre = True

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "pre":
            self._in_pre = False

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._in_pre:
            self.pre.append(data)


@pytest.fixture()
def report(tmp_path, figure_files):
    path = write_report(
        tmp_path / "out" / "report.html",
        scenario="paper",
        settings_toml=SETTINGS,
        metrics=METRICS,
        figures=figure_files,
        criteria=CRITERIA,
        departures=("Eq. (3) signs corrected: J·dω/dt = Te − T_L − B·ω.",),
    )
    text = path.read_text(encoding="utf-8")
    parser = ReportParser()
    parser.feed(text)
    parser.close()
    return path, text, parser


def test_figures_are_embedded_as_data_uris(report, figure_files):
    _, _, parser = report
    assert len(parser.images) == len(figure_files)
    # The speed comes first (with the verdict), the others in the order given.
    order = ["speed"] + [name for name in figure_files if name != "speed"]
    for src, name in zip(parser.images, order, strict=True):
        header, payload = src.split(",", 1)
        assert header == "data:image/png;base64"
        assert base64.b64decode(payload) == figure_files[name].read_bytes()


def test_the_report_opens_with_the_verdict_and_the_speed_against_its_reference(tmp_path,
                                                                                figure_files):
    path = write_report(
        tmp_path / "report.html", scenario="paper", settings_toml=SETTINGS, metrics=METRICS,
        figures=figure_files, criteria=CRITERIA,
        verdicts={"pi": {"status": "ok", "reason": ""},
                  "mmras": {"status": "not_tracking", "reason": "at t = 1.2 s it fell"}})
    text = path.read_text(encoding="utf-8")
    first_table = text.index("<table")
    verdict = text.index("<h2>Verdict</h2>")
    pi = text.index("(ok)</span> did its job")
    mmras = text.index("(not_tracking)</span> did not hold its speed reference: at t = 1.2 s")
    # The final speed against the reference, as a number, in the case's own line ...
    pi_speed = text.index("Final speed 1500.3 rpm against the reference 1500.0 rpm "
                          "(+0.2700 rpm, +0.02 %).")
    mmras_speed = text.index("Final speed -1499.5 rpm against the reference 1500.0 rpm")
    # ... and the speed figure, all before the first table.
    speed_figure = text.index(_data_uri(figure_files["speed"]))
    torque_figure = text.index(_data_uri(figure_files["torque"]))
    assert verdict < pi < pi_speed < mmras < mmras_speed < speed_figure < first_table
    assert torque_figure > first_table
    assert text.count(_data_uri(figure_files["speed"])) == 1  # not again among the figures


def _data_uri(file) -> str:
    return "data:image/png;base64," + base64.b64encode(file.read_bytes()).decode()


@pytest.mark.parametrize(("settings_toml", "expected"), [
    ('[reference]\nkind = "step"\nspeed_rpm = -1500.0\n', -1500.0),
    ('[reference]\nkind = "table"\nspeed_rpm = 1500.0\ntable_speed_rpm = [0.0, 800.0, 300.0]\n',
     300.0),
    ('[control]\nspeed_controller = "throttle"\n[reference]\nspeed_rpm = 0.0\n', None),
    ("not = [toml", None),
    ("", None),
])
def test_the_reference_is_the_one_the_run_ends_at(settings_toml, expected):
    assert final_speed_reference(settings_toml) == expected


@pytest.mark.parametrize(("speed", "reference", "expected"), [
    (1499.9893, 1500.0, "Final speed 1500.0 rpm against the reference 1500.0 rpm "
                        "(-0.01070 rpm, within 0.01 %)."),
    (-1450.0, -1500.0, "Final speed -1450.0 rpm against the reference -1500.0 rpm "
                       "(+50.00 rpm, +3.33 %)."),
    (12.5, 0.0, "Final speed 12.50 rpm against the reference 0 rpm (+12.50 rpm)."),
    (math.nan, 1500.0, "Final speed n/a rpm against the reference 1500.0 rpm."),
])
def test_the_speed_against_its_reference_reads_as_a_sentence(speed, reference, expected):
    assert speed_sentence({"final_speed_rpm": speed}, reference) == expected
    assert speed_sentence({}, reference) == ""


def test_a_throttle_drive_has_its_speed_without_a_reference(tmp_path):
    path = write_report(
        tmp_path / "report.html", scenario="esc", figures={},
        settings_toml='[control]\nspeed_controller = "throttle"\n[reference]\nspeed_rpm = 0.0\n',
        metrics={"throttle": {"final_speed_rpm": 20512.0}},
        verdicts={"throttle": {"status": "ok", "reason": ""}})
    assert "Final speed 20512.0 rpm (no speed reference)." in path.read_text(encoding="utf-8")


def test_report_has_metrics_and_criteria_tables(report):
    _, _, parser = report
    metrics_table, criteria_table = parser.tables
    assert metrics_table[0] == ["metric", "key", "unit", "pi", "mmras"]
    assert len(metrics_table) == 1 + len(METRICS["pi"])
    assert [row[-1] for row in criteria_table[1:]] == ["PASS", "FAIL"]


def test_metric_numbers_round_trip(report):
    _, _, parser = report
    rows = {row[1]: row for row in parser.tables[0][1:]}
    for column, case in enumerate(METRICS, start=3):
        for name, value in METRICS[case].items():
            text = rows[name][column]
            assert text == format_value(value)
            if math.isnan(value):
                assert text == "n/a"
            else:
                assert float(text) == pytest.approx(value, rel=5e-4)


def test_units_come_from_the_metric_names(report):
    _, _, parser = report
    units = {row[1]: row[2] for row in parser.tables[0][1:]}
    assert units["overshoot_pct"] == "%"
    assert units["rise_time_s"] == "s"
    assert units["final_speed_rpm"] == "rpm"
    assert units["torque_ripple_pp_nm"] == "N·m"
    assert units["switching_frequency_hz"] == "Hz"
    assert [unit_of(key) for key in ("emf_q_peak_v", "emf_lag_deg", "copper_loss_w",
                                     "current_ripple_pp_a")] == ["V", "° electrical", "W", "A"]


EVERY_METRIC = METRIC_NAMES + OBSERVER_METRIC_NAMES + POWER_METRIC_NAMES + ("log_period_s",)
"""Every metric a run computes (``bldcsim.simulation`` adds the log period to the three sets)."""


def test_every_metric_in_a_report_has_a_unit_and_a_plain_name(tmp_path):
    path = write_report(tmp_path / "report.html", scenario="paper", settings_toml="",
                        metrics={"pi": dict.fromkeys(EVERY_METRIC, 1.0)}, figures={})
    parser = ReportParser()
    parser.feed(path.read_text(encoding="utf-8"))
    rows = parser.tables[0][1:]
    assert [row[1] for row in rows] == list(EVERY_METRIC)
    for name, key, unit, _ in rows:
        assert unit, key
        assert unit == SUFFIX_UNITS[key.rsplit("_", 1)[-1]]
        assert name == METRIC_TITLES[key] and name != key.replace("_", " ")
    assert set(METRIC_TITLES) == set(EVERY_METRIC)  # no title for a metric that is gone


def test_a_metric_without_a_title_reads_as_its_words():
    assert title_of("new_thing_s") == "new thing s" and unit_of("new_thing_s") == "s"
    assert unit_of("count") == ""


def test_report_has_no_external_resources(report):
    _, text, parser = report
    assert "http://" not in text
    assert "https://" not in text
    assert all(link.startswith("data:") for link in parser.links)
    assert "script" not in parser.tags
    assert "link" not in parser.tags


def test_settings_are_escaped_verbatim(report):
    _, text, parser = report
    assert "".join(parser.pre) == SETTINGS
    assert "<script>" not in text


def test_departures_are_listed(report):
    _, text, _ = report
    assert "Eq. (3) signs corrected" in text


def test_report_is_written_atomically(report, tmp_path, monkeypatch):
    path, text, _ = report
    assert os.listdir(path.parent) == ["report.html"]

    def failing_replace(source, target):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        write_report(path, scenario="other", settings_toml="", metrics={}, figures={})
    assert path.read_text(encoding="utf-8") == text
    assert os.listdir(path.parent) == ["report.html"]


def test_saved_figures_are_png_files_without_temporaries(figure_files):
    folder = next(iter(figure_files.values())).parent
    assert sorted(os.listdir(folder)) == sorted(f"{name}.png" for name in figure_files)
    for file in figure_files.values():
        assert file.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")


def test_save_figures_rejects_paths_as_names(tmp_path, frame):
    with pytest.raises(ValueError, match="plain file name"):
        save_figures({"../speed": speed_figure({"pi": frame})}, tmp_path)


def test_thinned_torque_keeps_its_ripple():
    long_frame = drive_frame(duration=1.0)
    torque = torque_figure(long_frame).axes[0].get_lines()[0].get_ydata()
    assert len(long_frame) > 5 * MAX_POINTS
    assert len(torque) <= 1.1 * MAX_POINTS
    ripple = np.ptp(long_frame["torque"])
    assert [np.ptp(part) for part in np.array_split(torque, 10)] == pytest.approx([ripple] * 10)


def test_commutation_zoom_spans_one_and_a_half_sectors(frame):
    fig = commutation_figure(frame, TIMING)
    sector_ms = 1e3 * (60.0 / RPM) / 6.0
    for ax in fig.axes:
        times = ax.get_lines()[0].get_xdata()
        assert times[0] == pytest.approx(-0.75 * sector_ms, abs=2e3 * DT)
        assert times[-1] == pytest.approx(0.75 * sector_ms, abs=2e3 * DT)
    labels = [text.get_text() for text in fig.axes[0].texts]
    assert len(labels) == 2
    assert all(label.endswith("floating") for label in labels)


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e9, max_value=1e9))
def test_formatted_values_read_back(value):
    assert float(format_value(value)) == pytest.approx(value, rel=5e-4, abs=1e-300)
