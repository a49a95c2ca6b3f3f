"""Simulated trials: the library's pipeline run on the simulated robot, scored against the truth.

Everything here may read the simulator (it is where a real robot's run would be wired in
instead); nothing in the library does:

- :mod:`.scenes`: random pairs of the paper's shapes, control layouts, the trials' view;
- :mod:`.truth`: the truth channel (a camera tap keeping each frame's masks, tilts, errors);
- :mod:`.explore`: exploration trials (``artreg explore``);
- :mod:`.control`: goal-driven control trials, end to end (``artreg control``);
- :mod:`.demo`: the main job in one scene (``artreg demo``);
- :mod:`.groundtruth`: the stand-in observer of the ground-truth ablation.

Seed ranges for development and for reports are in :mod:`artreg.splits`.
"""
