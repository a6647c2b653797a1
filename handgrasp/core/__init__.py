"""The core: contacts, friction cones, the grasp map, the problems, their results and the one-call
functions. It knows no hand, no file format and no view; solver backends are found by name in
:mod:`handgrasp.solvers`. See ``docs/concepts.md``."""
