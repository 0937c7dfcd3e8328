"""freeswing: Cartesian-space control of manipulators with free-swinging passive joints.

The parts are subpackages, each layer importing only those below it:
``freeswing.systems`` (Drake LeafSystems and the paper's math),
``freeswing.diagrams`` (the scenario as data, models, the one builder
``add_closed_loop``, the one Simulator loop), ``freeswing.analysis``
(singularity maps, regions, certification), ``freeswing.runner`` (``run``:
scenario in, Run out), ``freeswing.sweeps`` (families of runs on Dask),
``freeswing.experiments`` (comparisons and studies made of runs),
``freeswing.plots`` (their figures) and ``freeswing.scenarios`` (the command
line); ``freeswing.records`` holds the output file formats.
"""
