"""Video evidence for conflicts: annotated, synchronized clips around the minimum TTC (pure core)."""

from .render import (
    ClipSource,
    EvidenceSpec,
    RenderInfo,
    TrackWindow,
    clip_frame_indices,
    label_objects,
    output_times,
    render_evidence,
)

__all__ = [
    "ClipSource",
    "EvidenceSpec",
    "RenderInfo",
    "TrackWindow",
    "clip_frame_indices",
    "label_objects",
    "output_times",
    "render_evidence",
]
