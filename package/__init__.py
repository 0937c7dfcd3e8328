"""freeswing: Cartesian-space control of manipulators with free-swinging passive joints.

The parts are subpackages: ``freeswing.systems`` (Drake LeafSystems and the
paper's math), ``freeswing.diagrams`` (models, scenarios, closed loops,
``run_tracking``), ``freeswing.analysis`` (singularity maps, regions,
certification) and ``freeswing.scenarios`` (the command line).
"""
