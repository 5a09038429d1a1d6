"""Ground-truth scenes and the evaluation harness for fusion and tracking (pure, no Django).

:func:`generate_scene` simulates an intersection with cameras, road users and a detector;
:func:`evaluate` scores pipeline output against the truth (see docs/accuracy.md).
"""

from .evaluate import Report, evaluate
from .generate import Scene, SceneConfig, congested, generate_scene, write_scene
from .render import DetectorModel

__all__ = ["DetectorModel", "Report", "Scene", "SceneConfig", "congested", "evaluate", "generate_scene", "write_scene"]
