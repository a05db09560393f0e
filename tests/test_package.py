"""The package as installed: optional features behind their extras, the metadata, the files the
wheel must carry."""

import fnmatch
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "bldcsim"
OPTIONAL = ("dask", "distributed", "gymnasium", "cffi", "pythonfmu", "fmpy")
NEEDS_EXTRA = {"bldcsim.env": "gym", "bldcsim.fmu.variables": "fmu",
               "bldcsim.fmu.drive_slave": "fmu", "bldcsim.fmu.plant_slave": "fmu"}
"""The modules that cannot be imported without an extra, and the extra their refusal names."""
HIDE_OPTIONAL = "import sys\n" + "".join(f"sys.modules[{name!r}] = None\n" for name in OPTIONAL)


def _python(code: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter, with the extras' packages made unimportable."""
    return subprocess.run([sys.executable, "-c", HIDE_OPTIONAL + code, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_every_module_but_the_env_imports_without_the_extras():
    # Importing, not running: the CLI and the batch commands must not need the extras to load.
    done = _python(
        "import importlib, pkgutil\n"
        "import bldcsim, bldcsim.cli\n"
        f"extras = {NEEDS_EXTRA!r}\n"
        "names = [m.name for m in pkgutil.walk_packages(bldcsim.__path__, 'bldcsim.')]\n"
        "for name in names:\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except ImportError as error:\n"
        "        if f'bldcsim[{extras.get(name)}]' not in str(error):\n"
        "            raise\n"
        "        extras.pop(name)\n"
        "print(len(names), sorted(extras))\n")
    assert done.returncode == 0, done.stderr
    count, unrefused = done.stdout.split(" ", 1)
    assert int(count) > 50  # the walk found the package's modules
    assert unrefused.strip() == "[]"  # each module of an extra named it


@pytest.mark.parametrize("command", ["sweep", "tune", "robustness", "compare"])
def test_a_scheduler_without_dask_is_one_line_naming_the_extra(command, tmp_path):
    out = tmp_path / "out"
    done = _python("from bldcsim.cli import main\nsys.exit(main(sys.argv[1:]))\n",
                   command, "--scheduler", "tcp://127.0.0.1:8786", "--out", str(out),
                   cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("bldcsim: error: --scheduler tcp://127.0.0.1:8786: ")
    assert 'pip install "bldcsim[dask]"' in lines[0]
    assert not out.exists()


def test_the_env_without_gymnasium_names_the_extra():
    done = _python(
        "try:\n"
        "    import bldcsim.env\n"
        "except ImportError as error:\n"
        "    print(error)\n"
        "else:\n"
        "    print('imported')\n")
    assert done.returncode == 0, done.stderr
    assert 'pip install "bldcsim[gym]"' in done.stdout


def test_a_c_speed_law_without_cffi_names_the_extra():
    done = _python(
        "import bldcsim\n"
        "from bldcsim.build import controller_params\n"
        "settings = bldcsim.load_config('paper', {'control.speed_controller': 'c',\n"
        "                               'control.c.library': sys.argv[1]})\n"
        "try:\n"
        "    controller_params(settings)\n"
        "except bldcsim.ConfigError as error:\n"
        "    print(error)\n", sys.executable)
    assert done.returncode == 0, done.stderr
    assert "control.speed_controller: 'c' needs cffi" in done.stdout
    assert "bldcsim[c]" in done.stdout


def test_the_optional_packages_are_extras_and_the_test_extra_has_them():
    project = _project()
    extras = project["optional-dependencies"]
    core = {Requirement(text).name for text in project["dependencies"]}
    assert not core & set(OPTIONAL)
    for extra in ("dask", "gym", "c", "fmu"):
        assert {str(Requirement(text)) for text in extras[extra]} <= {
            str(Requirement(text)) for text in extras["test"]}
        assert {str(Requirement(text)) for text in extras[extra]} <= {
            str(Requirement(text)) for text in extras["all"]}


def test_every_dependency_has_a_lower_bound():
    project = _project()
    every = project["dependencies"] + [text for texts in project["optional-dependencies"]
                                       .values() for text in texts]
    unbounded = [text for text in every
                 if not any(spec.operator in (">=", "==", "~=")
                            for spec in Requirement(text).specifier)]
    assert not unbounded


def test_the_wheel_carries_every_file_the_package_reads():
    # Everything in the package folder that is not Python source is matched by package-data.
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text()
                             )["tool"]["setuptools"]["package-data"]["bldcsim"]
    data = [path.relative_to(PACKAGE).as_posix() for path in PACKAGE.rglob("*")
            if path.is_file() and path.suffix not in (".py", ".pyc")
            and "__pycache__" not in path.parts]
    assert "presets/paper.toml" in data
    assert [name for name in data
            if not any(fnmatch.fnmatch(name, pattern) for pattern in patterns)] == []
