"""bldcsim keeps no state of the process: importing it changes nothing outside it, and each run
draws its sensor noise from a generator of its own."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from bldcsim.model.noise import new_noise_state, normal, seed_noise

SENSORED_SHORT = {"control.sensorless": False, "simulation.duration": 0.005,
                  "sensors.current_noise": 0.05, "sensors.voltage_noise": 0.5}


def _python(code: str, cache: Path) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "NUMBA_CACHE_DIR": str(cache)}, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_importing_bldcsim_leaves_numbas_cache_folder_and_the_warning_filters_alone(tmp_path):
    # What bldcsim's dependencies do when they are imported is theirs: import them first.
    dependencies = _python("import sys, bldcsim\nprint(' '.join(sorted(name for name in "
                           "sys.modules if name.split('.')[0] != 'bldcsim')))", tmp_path)
    code = (
        "import importlib, warnings, numba\n"
        f"for name in {dependencies.split()!r}:\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except Exception:\n"
        "        pass\n"
        "before = (numba.config.CACHE_DIR, list(warnings.filters))\n"
        "import bldcsim\n"
        "from bldcsim.jit_cache import folder_in_use\n"
        "from bldcsim.model.noise import new_noise_state, seed_noise\n"
        "assert numba.config.CACHE_DIR == before[0], 'the cache folder changed'\n"
        "added = [f for f in warnings.filters if f not in before[1]]\n"
        "assert list(warnings.filters) == before[1], f'filters added: {added}'\n"
        "seed_noise(new_noise_state(), 1)\n"
        "print(folder_in_use())\n")
    folder = Path(_python(code, tmp_path).strip())
    assert folder.parent == tmp_path and folder.name.startswith("bldcsim-")
    # bldcsim's own compiled function caches there all the same.
    assert any("seed_noise" in path.name for path in folder.rglob("*.nbi"))


@njit
def _numba_global_draws(seed: int, count: int) -> np.ndarray:
    np.random.seed(seed)
    out = np.empty(count)
    for j in range(count):
        out[j] = np.random.normal(0.25, 0.02) if j % 3 else np.random.normal()
    return out


@njit
def _own_draws(state, seed: int, count: int) -> np.ndarray:
    seed_noise(state, seed)
    out = np.empty(count)
    for j in range(count):
        out[j] = normal(state, 0.25, 0.02) if j % 3 else normal(state, 0.0, 1.0)
    return out


@pytest.mark.parametrize("seed", [0, 1, 12345, 2**31 - 1])
def test_a_runs_generator_draws_what_numbas_global_one_drew(seed):
    # 5000 draws: past the 624-word twist several times, normal pairs split across calls.
    expected = _numba_global_draws(seed, 5000)
    got = _own_draws(new_noise_state(), seed, 5000)
    np.testing.assert_array_equal(got, expected)
    assert np.std(got[1::3]) == pytest.approx(0.02, rel=0.05)


def test_two_generators_do_not_share_a_stream():
    first, second = new_noise_state(), new_noise_state()
    seed_noise(first, 4)
    seed_noise(second, 4)
    interleaved = [(normal(first, 0.0, 1.0), normal(second, 0.0, 1.0)) for _ in range(50)]
    np.testing.assert_array_equal([a for a, _ in interleaved], [b for _, b in interleaved])


def test_two_noisy_environments_stepped_in_turn_give_each_its_own_episode():
    pytest.importorskip("gymnasium")
    from bldcsim.env import BldcEnv

    actions = np.random.default_rng(7).integers(0, 7, 120)

    def fresh(seed):
        env = BldcEnv("paper", "switch_states", SENSORED_SHORT)
        return env, [env.reset(seed=seed)[0]]

    alone = {}
    for seed in (11, 12):
        env, observations = fresh(seed)
        observations += [env.step(int(action))[0] for action in actions]
        alone[seed] = np.array(observations)
    (a, seen_a), (b, seen_b) = fresh(11), fresh(12)
    for action in actions:
        seen_a.append(a.step(int(action))[0])
        seen_b.append(b.step(int(action))[0])
    np.testing.assert_array_equal(np.array(seen_a), alone[11])
    np.testing.assert_array_equal(np.array(seen_b), alone[12])
    assert not np.array_equal(alone[11][:, 0], alone[12][:, 0])  # the noise is there


def test_a_long_compile_is_announced_once_on_the_command_line(capsys):
    import logging
    import time

    from bldcsim.cli import _show_notices
    from bldcsim.jit_cache import compile_notice

    _show_notices()
    with compile_notice("the drive (dtc + smo + pi + rls)", after_s=0.05):
        time.sleep(0.3)  # as a compile that takes longer than the notice's delay
    with compile_notice("the drive (a cached one)", after_s=0.5):
        pass  # as a load from the cache: no notice
    time.sleep(0.6)
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "bldcsim: compiling the drive (dtc + smo + pi + rls): the first run of this combination "
        "of parts, typically one to a few minutes; later runs load it from the cache"]
    assert logging.getLogger("bldcsim").level == logging.INFO
