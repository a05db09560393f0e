"""Self-contained HTML report of a run.

The report is one HTML file: figures are embedded as base64 ``data:`` URIs and the style sheet is
inline, so it opens anywhere without network access or companion files. All text is HTML-escaped.

It opens with the answer: each case's verdict, its final speed against the speed reference as a
number, and the speed figure; then what was run, the metrics (each with its plain-language name,
key and unit, :mod:`bldcsim.analysis.metric_names`), the criteria, the other figures, the
settings and the departures from the paper.
"""

import base64
import html
import math
import mimetypes
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from bldcsim.analysis.metric_names import title_of, unit_of
from bldcsim.files import write_bytes_atomic

SIGNIFICANT_DIGITS = 4
"""Significant digits of the numbers in the report (integer digits are never dropped)."""

MIN_DECIMALS = 1
"""Fewest decimals of a number in fixed notation (so 1500.27 rpm reads 1500.3)."""

HEADLINE_FIGURE = "speed"
"""File stem of the figure shown with the verdict, before the tables: the speed against its
reference."""

MISSING = "—"
"""Cell text of a metric that a case does not have."""

UNDEFINED = "n/a"
"""Cell text of an undefined (NaN) metric."""

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #bbb; padding: 0.3em 0.7em; }
th { background: #eee; text-align: left; }
td.number { text-align: right; font-variant-numeric: tabular-nums; }
td.pass { background: #d8f0d8; font-weight: bold; }
td.fail { background: #f6d2d2; font-weight: bold; }
span.pass { background: #d8f0d8; font-weight: bold; }
span.fail { background: #f6d2d2; font-weight: bold; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; }
pre { background: #f6f6f6; padding: 1em; overflow-x: auto; }
"""


@dataclass(frozen=True)
class Criterion:
    """One acceptance criterion, evaluated on one case.

    Parameters
    ----------
    case
        Case the criterion was evaluated on, e.g. ``"mmras"``.
    name
        Short description, e.g. ``"overshoot"``.
    metric
        Name of the metric it judges, e.g. ``"overshoot_pct"`` (sets the unit shown).
    limit_text
        The limit as text, e.g. ``"<= 0.5 %"``.
    passed
        Whether the case met the limit; None where the criterion does not apply.
    value
        The value of the metric.
    window
        Over which part of the run the metric is taken, or why the criterion does not apply.
    """

    case: str
    name: str
    metric: str
    limit_text: str
    passed: bool | None
    value: float
    window: str = ""


def format_value(value: float) -> str:
    """Format a metric value for the report.

    Values are shown in fixed notation with :data:`SIGNIFICANT_DIGITS` significant digits but at
    least :data:`MIN_DECIMALS` decimals (integer digits are never dropped), magnitudes below 10⁻³
    in exponent notation, zero as ``0`` and NaN as :data:`UNDEFINED`. ``float`` of the text
    recovers the value to the shown precision.
    """
    value = float(value)
    if math.isnan(value):
        return UNDEFINED
    if value == 0.0:
        return "0"
    if math.isinf(value):
        return str(value)
    if abs(value) < 1e-3:
        return f"{value:.{SIGNIFICANT_DIGITS - 1}e}"
    decimals = max(MIN_DECIMALS, SIGNIFICANT_DIGITS - 1 - math.floor(math.log10(abs(value))))
    return f"{value:.{decimals}f}"


def write_report(
    path: str | os.PathLike[str],
    *,
    scenario: str,
    settings_toml: str,
    metrics: Mapping[str, Mapping[str, float]],
    figures: Mapping[str, Path],
    criteria: Sequence[Criterion] = (),
    departures: Sequence[str] = (),
    verdicts: Mapping[str, Mapping[str, str]] | None = None,
    speed_reference_rpm: float | None = None,
) -> Path:
    """Write the HTML report of a run, atomically.

    Parameters
    ----------
    path
        Report file to write; its folder is created if needed.
    scenario
        Name of the scenario that was run.
    settings_toml
        Fully resolved settings of the run, as TOML text.
    metrics
        Metrics per case: ``{case: {metric: value}}``; shown side by side, one column per case.
    figures
        Figure files to embed, by caption, in the order given; the one whose file is named
        :data:`HEADLINE_FIGURE` (the speed) comes first, with the verdict.
    criteria
        Acceptance criteria to tabulate with pass/fail.
    departures
        Departures of this implementation from the printed paper, one sentence each.
    verdicts
        Each case's verdict, ``{case: {"status": …, "reason": …}}``, said first.
    speed_reference_rpm
        The speed reference the run ends at, rpm, which each case's final speed is set
        against; by default read from the settings (:func:`final_speed_reference`).

    Returns
    -------
    Path
        The written report.
    """
    path = Path(path)
    if speed_reference_rpm is None:
        speed_reference_rpm = final_speed_reference(settings_toml)
    headline = {caption: file for caption, file in figures.items()
                if Path(file).stem == HEADLINE_FIGURE}
    others = {caption: file for caption, file in figures.items() if caption not in headline}
    body = [
        f"<h1>bldcsim report: {html.escape(scenario)}</h1>",
        _verdict_section(verdicts or {}, metrics, speed_reference_rpm),
        "\n".join(_figure(caption, Path(file)) for caption, file in headline.items()),
        _scenario_section(scenario, metrics),
        _metrics_section(metrics),
        _criteria_section(criteria),
        figures_section(others),
        settings_section(settings_toml),
        _departures_section(departures),
    ]
    document = html_page(f"bldcsim report: {scenario}", "\n".join(part for part in body if part))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(path, document.encode("utf-8"))
    return path


def final_speed_reference(settings_toml: str) -> float | None:
    """The speed reference (rpm) a run of these settings ends at: a table's last speed, else
    ``reference.speed_rpm``; None for a throttle drive (which has no speed reference) or where
    the settings do not say."""
    try:
        settings = tomllib.loads(settings_toml)
    except tomllib.TOMLDecodeError:
        return None
    if settings.get("control", {}).get("speed_controller") == "throttle":
        return None
    reference = settings.get("reference", {})
    if reference.get("kind") == "table":
        speeds = reference.get("table_speed_rpm") or []
        return float(speeds[-1]) if speeds else None
    speed = reference.get("speed_rpm")
    return float(speed) if isinstance(speed, int | float) else None


def html_page(title: str, body: str) -> str:
    """Wrap a body in a complete HTML document with the inline style sheet."""
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n"
        f"<body>\n{body}\n</body>\n</html>\n"
    )


VERDICT_WORDS: Mapping[str, str] = {
    "ok": "did its job: it started and held its reference within the tolerance",
    "not_tracking": "did not hold its speed reference",
    "start_failed": "failed to start",
    "tripped": "tripped a protection",
    "diverged": "stopped early: the simulation diverged",
}
"""A verdict's status in plain words."""


def _verdict_section(verdicts: Mapping[str, Mapping[str, str]],
                     metrics: Mapping[str, Mapping[str, float]],
                     reference_rpm: float | None) -> str:
    """Whether each case's drive did its job, in plain words, and its final speed against the
    reference, before anything else."""
    cases = list(dict.fromkeys([*verdicts, *metrics]))
    if not cases:
        return ""
    items = []
    for case in cases:
        parts = []
        if case in verdicts:
            status = verdicts[case]["status"]
            words = VERDICT_WORDS.get(status, status)
            reason = f": {verdicts[case]['reason']}" if verdicts[case].get("reason") else "."
            css = "pass" if status == "ok" else "fail"
            parts.append(f'<span class="{css}"><code>{html.escape(case)}</code> '
                         f"({html.escape(status)})</span> {html.escape(words + reason)}")
        else:
            parts.append(f"<code>{html.escape(case)}</code>")
        speed = speed_sentence(metrics.get(case, {}), reference_rpm)
        if speed:
            parts.append(html.escape(speed))
        items.append("<li>" + "<br>".join(parts) + "</li>")
    failed = sum(verdict["status"] != "ok" for verdict in verdicts.values())
    if not verdicts:
        summary = "No verdict was given."
    elif failed:
        summary = f"{failed} of {len(verdicts)} cases failed."
    else:
        summary = "Every case's drive did its job."
    return f"<h2>Verdict</h2>\n<p>{summary}</p>\n<ul>\n" + "\n".join(items) + "\n</ul>"


def speed_sentence(metrics: Mapping[str, float], reference_rpm: float | None) -> str:
    """``Final speed 1499.8 rpm against the reference 1500.0 rpm (-0.2000 rpm, -0.01 %).``;
    '' without a final speed."""
    speed = metrics.get("final_speed_rpm")
    if speed is None:
        return ""
    text = f"Final speed {format_value(speed)} rpm"
    if reference_rpm is None:
        return text + " (no speed reference)."
    text += f" against the reference {format_value(reference_rpm)} rpm"
    error = float(speed) - reference_rpm
    if math.isnan(error):
        return text + "."
    offset = f"{'-' if error < 0.0 else '+'}{format_value(abs(error))} rpm"
    if reference_rpm == 0.0:
        return text + f" ({offset})."
    share = 100.0 * error / abs(reference_rpm)
    share_text = f"{share:+.2f} %" if abs(share) >= 0.005 else "within 0.01 %"
    return text + f" ({offset}, {share_text})."


def _scenario_section(scenario: str, metrics: Mapping[str, Mapping[str, float]]) -> str:
    """Say what was run: the scenario and its cases."""
    cases = ", ".join(f"<code>{html.escape(case)}</code>" for case in metrics) or "none"
    return (
        "<h2>What was run</h2>\n"
        f"<p>Scenario <code>{html.escape(scenario)}</code>; cases: {cases}. "
        "The resolved settings are listed at the end of this report.</p>"
    )


def _metrics_section(metrics: Mapping[str, Mapping[str, float]]) -> str:
    """Metrics table: one row per metric (its plain-language name, key and unit), one column
    per case."""
    cases = list(metrics)
    names = list(dict.fromkeys(name for values in metrics.values() for name in values))
    header = "".join(f"<th>{html.escape(case)}</th>" for case in cases)
    rows = [
        f"<tr><th>{html.escape(title_of(name))}</th><td><code>{html.escape(name)}</code></td>"
        f"<td>{html.escape(unit_of(name))}</td>"
        + "".join(_metric_cell(metrics[case], name) for case in cases)
        + "</tr>"
        for name in names
    ]
    return (
        '<h2>Metrics</h2>\n<table class="metrics">\n'
        f"<thead><tr><th>metric</th><th>key</th><th>unit</th>{header}</tr></thead>\n"
        f"<tbody>\n{chr(10).join(rows)}\n</tbody>\n</table>"
    )


def _metric_cell(values: Mapping[str, float], name: str) -> str:
    """Table cell of one metric of one case."""
    text = format_value(values[name]) if name in values else MISSING
    return f'<td class="number">{html.escape(text)}</td>'


def _criteria_section(criteria: Sequence[Criterion]) -> str:
    """Criteria table with a pass/fail column and a count of the passes."""
    if not criteria:
        return "<h2>Criteria</h2>\n<p>No acceptance criteria apply to this scenario.</p>"
    applicable = [criterion for criterion in criteria if criterion.passed is not None]
    passed = sum(bool(criterion.passed) for criterion in applicable)
    skipped = len(criteria) - len(applicable)
    rows = "\n".join(_criterion_row(criterion) for criterion in criteria)
    return (
        f"<h2>Criteria</h2>\n<p>{passed} of {len(applicable)} applicable criteria passed"
        + (f"; {skipped} do not apply to these settings" if skipped else "") + ".</p>\n"
        '<table class="criteria">\n<thead><tr><th>case</th><th>criterion</th><th>metric</th>'
        "<th>window</th><th>limit</th><th>value</th><th>unit</th><th>result</th></tr></thead>\n"
        f"<tbody>\n{rows}\n</tbody>\n</table>"
    )


def _criterion_row(criterion: Criterion) -> str:
    """Table row of one criterion."""
    verdict = {True: "pass", False: "fail", None: "n/a"}[criterion.passed]
    cells = (
        f"<td>{html.escape(criterion.case)}</td>",
        f"<td>{html.escape(criterion.name)}</td>",
        f"<td><code>{html.escape(criterion.metric)}</code></td>",
        f"<td>{html.escape(criterion.window)}</td>",
        f"<td>{html.escape(criterion.limit_text)}</td>",
        f'<td class="number">{html.escape(format_value(criterion.value))}</td>',
        f"<td>{html.escape(unit_of(criterion.metric))}</td>",
        f'<td class="{verdict.replace("/", "")}">{verdict.upper()}</td>',
    )
    return f"<tr>{''.join(cells)}</tr>"


def figures_section(figures: Mapping[str, Path]) -> str:
    """Figures, embedded as data URIs, each with its caption."""
    items = [_figure(caption, Path(file)) for caption, file in figures.items()]
    return "<h2>Figures</h2>\n" + ("\n".join(items) or "<p>No figures.</p>")


def _figure(caption: str, file: Path) -> str:
    """One figure, embedded, with its caption."""
    return (f'<figure><img src="{_data_uri(file)}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _data_uri(file: Path) -> str:
    """The content of a file as a base64 ``data:`` URI, typed from its suffix."""
    mime = mimetypes.guess_type(file.name)[0] or "application/octet-stream"
    return f"data:{mime};base64,{base64.b64encode(file.read_bytes()).decode('ascii')}"


def settings_section(settings_toml: str) -> str:
    """The resolved settings, verbatim."""
    return f"<h2>Resolved settings</h2>\n<pre>{html.escape(settings_toml)}</pre>"


def _departures_section(departures: Sequence[str]) -> str:
    """Bulleted list of the departures from the printed paper."""
    if not departures:
        return "<h2>Departures from the paper</h2>\n<p>None listed.</p>"
    items = "\n".join(f"<li>{html.escape(text)}</li>" for text in departures)
    return f"<h2>Departures from the paper</h2>\n<ul>\n{items}\n</ul>"
