"""Controller parts written in C: the interface header (:data:`library.INCLUDE_DIR`), the
compiled library's cache and checks (:mod:`bldcsim.c.library`), and the calls from the compiled
loop into it (:mod:`bldcsim.c.calls`)."""
