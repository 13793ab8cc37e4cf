"""SDFNet Studio's core: everything that works without a window.

Scenes of signed-distance primitives (``scene``, ``primitives``), their GLSL (``codegen``,
``render``) and torch (``sdf_torch``, ``evaluate``) evaluations, and the original SDFNet CSV
(``csvio``). Heavy modules (torch, moderngl) load only when their functions are used.
"""
__version__ = "0.1.0"
