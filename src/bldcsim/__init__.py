"""bldcsim: simulator of position-sensorless brushless DC motor drives.

>>> import bldcsim
>>> result = bldcsim.simulate(bldcsim.load_config("paper"))
>>> result.metrics["final_speed_rpm"]  # doctest: +SKIP
"""

from bldcsim.jit_cache import import_compiled_modules

import_compiled_modules()  # before anything else: their functions' cache folder is fixed then

from bldcsim.config import ConfigError, Settings  # noqa: E402
from bldcsim.results import Result  # noqa: E402
from bldcsim.scenarios import load_config  # noqa: E402
from bldcsim.simulation import simulate  # noqa: E402

__all__ = ["ConfigError", "Result", "Settings", "load_config", "simulate"]
