"""The first run of several cases compiles their loops side by side
(``bldcsim.tuning.compile_ahead``), and only those the disk cache lacks."""

import json
import os
import subprocess
import sys
from pathlib import Path

import bldcsim
from bldcsim.run_folder import with_controller
from bldcsim.simulation import needs_compiling
from bldcsim.tuning.compile_ahead import compile_ahead

TESTS = Path(__file__).parent


def test_cases_the_cache_holds_compile_nothing_ahead():
    paper = bldcsim.load_config("paper", {"simulation.duration": 0.01})
    cases = [with_controller(paper, law) for law in ("pi", "mmras")]
    for case in cases:
        bldcsim.simulate(case)  # (compiled, or loaded from the cache)
    assert not any(needs_compiling(case) for case in cases)
    assert compile_ahead(cases) == 0


CHILD = """
import json, logging, os, sys
import bldcsim
from bldcsim.run_folder import with_controller
from bldcsim.simulation import needs_compiling
from bldcsim.tuning.compile_ahead import compile_ahead
from compile_stub import note_process
logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(message)s")
paper = bldcsim.load_config("paper", {"simulation.duration": 0.01})
cases = [with_controller(paper, law) for law in ("pi", "mmras")]
missing = [needs_compiling(case) for case in cases]
one_core = compile_ahead(cases, cores=1, compile_one=note_process)
alone = compile_ahead(cases[:1], compile_one=note_process)
both = compile_ahead(cases, cores=2, compile_one=note_process)
print(json.dumps({"missing": missing, "one_core": one_core, "alone": alone, "both": both,
                  "pid": os.getpid()}))
"""


def test_two_cases_the_cache_lacks_are_compiled_each_in_a_process_of_its_own(tmp_path):
    # An empty compile cache, so that no loop is held; the stand-in notes the processes.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               COMPILE_STUB_FOLDER=str(tmp_path),
               PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    outcome = json.loads(lines[-1])
    assert outcome["missing"] == [True, True]
    # One core, or one case to compile: left to the run (nothing done ahead).
    assert (outcome["one_core"], outcome["alone"]) == (0, 0)
    assert outcome["both"] == 2
    pids = {law: int((tmp_path / f"{law}.pid").read_text()) for law in ("pi", "mmras")}
    assert len(set(pids.values())) == 2 and outcome["pid"] not in pids.values()
    assert [line for line in lines if line.startswith("compiling 2 drives in 2 processes")]


def test_compiling_ahead_that_fails_leaves_each_case_to_its_run(tmp_path):
    # The stand-in fails in its process (no folder to write to): a notice, nothing compiled
    # ahead, no error for the run.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               COMPILE_STUB_FOLDER=str(tmp_path / "missing"),
               PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    code = CHILD.replace('one_core = compile_ahead(cases, cores=1, compile_one=note_process)\n',
                         '').replace('"one_core": one_core, ', '')
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    assert json.loads(lines[-1])["both"] == 0
    assert [line for line in lines if line.startswith("compiling ahead stopped (")]
