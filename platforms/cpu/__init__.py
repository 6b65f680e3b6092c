"""The ``cpu`` platform: numba-compiled, parallel kernels (work in progress)."""
raise ImportError("the cpu platform is not built yet")
