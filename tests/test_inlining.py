"""The loop compiled with numba's inlining and without it gives the same run, to the last bit
(bldcsim.inlining): the test suite compiles without it."""

import os
import subprocess
import sys

import numpy as np

import bldcsim
from bldcsim.inlining import CHOICES, INLINE
from bldcsim.jit_cache import folder_in_use

OTHER = next(choice for choice in CHOICES if choice != INLINE)
RUN = {"simulation.duration": 0.4}  # the paper's sensorless drive: alignment, go, hand-over
COLUMNS = ("speed_rpm", "torque", "i_a", "i_b", "theta_e_est", "torque_ref", "mode")


def test_the_run_is_the_same_whether_its_loop_was_inlined_or_not(tmp_path):
    here = bldcsim.simulate(bldcsim.load_config("paper", RUN)).frame
    out = tmp_path / "other.npy"
    code = ("import sys, numpy as np, bldcsim\n"
            f"frame = bldcsim.simulate(bldcsim.load_config('paper', {RUN!r})).frame\n"
            f"np.save(sys.argv[1], frame[list({COLUMNS!r})].to_numpy(dtype=float))\n"
            "from bldcsim.jit_cache import folder_in_use\nprint(folder_in_use())\n")
    done = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True,
                          text=True, timeout=1800,
                          env={**os.environ, "BLDCSIM_INLINE": OTHER})
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() != str(folder_in_use())  # the other mode's own cache folder
    other = np.load(out)
    mine = here[list(COLUMNS)].to_numpy(dtype=float)
    assert other.shape == mine.shape and len(mine) > 10_000
    np.testing.assert_array_equal(other, mine)
    assert np.ptp(mine[:, 0]) > 100.0  # the rotor did turn
