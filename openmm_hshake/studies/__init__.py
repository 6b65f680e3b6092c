"""Studies built on the library: named scenes, error against run time, sweeps, the paper.

* :mod:`.scenes`: the paper's scenes, ready to simulate;
* :mod:`.accuracy`: error against wall time over scheme × δt × solver grids;
* :mod:`.sweep`: independent runs over a parameter grid on Dask;
* :mod:`.paper`: the reproduction of the paper's Sec. IV, one module per study.

The core (``hydro``, ``constraints``, ``dynamics``, ``openmm``, ``builders``)
never imports from here.
"""
