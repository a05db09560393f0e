"""mkdocs-gallery settings that mkdocs.yml cannot hold: the arguments each example runs with.

The examples write their figure to ``docs/figures/`` when run as scripts from the repository's
root. In the gallery they run from their own folder and their figures are taken from
matplotlib, so the file they write goes to a scratch folder instead.
"""

import tempfile
from pathlib import Path

SCRATCH = Path(tempfile.gettempdir()) / "bldcsim-gallery"

FIGURE_EXAMPLES = {"esc_starts", "inductance_mismatch", "pwm_modes", "timing_advance"}
"""Examples whose one argument is the PNG they write."""

ARGUMENTS: dict[str, list[str]] = {"random_agent": ["1"]}
"""Examples run with other arguments than their defaults, to keep the build short: one episode
of the random agent."""


def reset_argv(script) -> list[str]:
    """The command-line arguments of one example in the gallery.

    Parameters
    ----------
    script : mkdocs_gallery.gen_data_model.GalleryScript
        The example about to run.

    Returns
    -------
    list of str
        ``sys.argv[1:]`` for it.

    """
    name = Path(script.src_py_file).stem
    if name in FIGURE_EXAMPLES:
        SCRATCH.mkdir(parents=True, exist_ok=True)
        return [str(SCRATCH / f"{name}.png")]
    return list(ARGUMENTS.get(name, []))


conf = {"reset_argv": reset_argv}
