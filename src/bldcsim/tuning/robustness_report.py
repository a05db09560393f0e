"""``report.html`` of a robustness study: one self-contained page, like a run's report."""

import html
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from bldcsim.analysis.report import (
    figures_section,
    format_value,
    html_page,
    settings_section,
)
from bldcsim.files import write_bytes_atomic
from bldcsim.tuning.robustness_outputs import ALL_PASS, CRITERIA
from bldcsim.tuning.tolerances import Tolerance


def write_robustness_report(path: Path, *, scenario: str, settings_toml: str, seed: int,
                            tolerances: Sequence[Tolerance], summary: pd.DataFrame,
                            figures: Mapping[str, Path]) -> Path:
    """Write the report of a study, atomically.

    Parameters
    ----------
    path : Path
        The report file.
    scenario : str
        The scenario's name.
    settings_toml : str
        The nominal settings (the controller's model pinned), as TOML.
    seed : int
        The seed of the draws.
    tolerances : sequence of Tolerance
        What was varied.
    summary : DataFrame
        The rows of ``summary.csv``.
    figures : mapping
        Figure files by caption.
    """
    runs = int(summary["runs"].iloc[-1])
    body = [
        f"<h1>bldcsim robustness: {html.escape(scenario)}</h1>",
        "<h2>What was run</h2>",
        f"<p>Scenario <code>{html.escape(scenario)}</code>, {runs} runs (seed {seed}). The "
        "plant was drawn within the tolerances below; the controller's model "
        "(<code>control.motor</code>) was held at the nominal motor. A reverse run is its "
        "forward one with the speed reference and the load torque mirrored.</p>",
        _tolerance_table(tolerances),
        "<h2>Pass rates</h2>",
        _summary_table(summary),
        figures_section(figures),
        settings_section(settings_toml),
    ]
    document = html_page(f"bldcsim robustness: {scenario}", "\n".join(body))
    write_bytes_atomic(path, document.encode("utf-8"))
    return path


def _tolerance_table(tolerances: Sequence[Tolerance]) -> str:
    rows = "\n".join(
        f"<tr><td><code>{html.escape(t.key)}</code></td><td>{html.escape(t.text)}</td>"
        f'<td class="number">{format_value(t.low)}</td>'
        f'<td class="number">{format_value(t.high)}</td>'
        f"<td>{'log-uniform' if t.log else 'uniform'}</td></tr>" for t in tolerances)
    return ("<table>\n<thead><tr><th>setting</th><th>tolerance</th><th>low</th><th>high</th>"
            f"<th>drawn</th></tr></thead>\n<tbody>\n{rows}\n</tbody>\n</table>")


def _summary_table(summary: pd.DataFrame) -> str:
    labels = {**{f"{flag}_pct": f"{text} (%)" for flag, text in CRITERIA.items()},
              f"{ALL_PASS}_pct": "all three (%)"}
    columns = [column for column in summary.columns if column != "direction"]
    header = "".join(f"<th>{html.escape(labels.get(column, column))}</th>"
                     for column in columns)
    rows = "\n".join(
        f"<tr><th>{html.escape(str(row['direction']))}</th>"
        + "".join(f'<td class="number">{_cell(row[column])}</td>' for column in columns)
        + "</tr>" for row in summary.to_dict("records"))
    return (f"<table>\n<thead><tr><th>direction</th>{header}</tr></thead>\n"
            f"<tbody>\n{rows}\n</tbody>\n</table>")


def _cell(value: object) -> str:
    if isinstance(value, float):
        return html.escape(format_value(value))
    return html.escape(str(value))
