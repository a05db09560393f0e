"""Whether numba inlines bldcsim's small compiled functions into their callers.

Inlined (numba's own inlining of its intermediate representation, the option ``always``) the
compiled loop is one function: faster to run (by 2 to 20 % for the drives measured) and several
times slower to compile (the ESC drive: minutes instead of about one). The environment
variable ``BLDCSIM_INLINE=never``, read when bldcsim is imported, compiles every function on
its own instead; the runs are the same to the last bit (``tests/test_inlining.py``), and the
compiled code is cached in a folder of its own (:mod:`bldcsim.jit_cache`). The test suite
compiles this way.
"""

import os

ENVIRONMENT_VARIABLE = "BLDCSIM_INLINE"
CHOICES = ("always", "never")
INLINE = os.environ.get(ENVIRONMENT_VARIABLE) or "always"
"""numba's ``inline`` option for bldcsim's small compiled functions: ``"always"`` or
``"never"``."""
if INLINE not in CHOICES:
    raise ImportError(f"{ENVIRONMENT_VARIABLE}={INLINE!r}: not one of {', '.join(CHOICES)}")
