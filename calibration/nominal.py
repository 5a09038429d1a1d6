"""The lens a camera without a lens calibration is mapped with: a nominal pinhole without distortion.

A ground calibration (point pairs, or a homography) is enough to map a camera's pixels to the plan;
the lens calibration (K, distortion) only refines it. Fusion still needs *some* K to recover the
camera's pose from H, so a camera with none is given an ideal pinhole here; the tracking stage says
when it used one, and calibrating the lens in the workbench replaces it. This is the one rule the
analysis, its pre-flight check, the evidence and ``manage.py analyze`` share.
"""

from __future__ import annotations

from typing import Any

#: For a camera with no lens calibration: an ideal pinhole with its principal point at the centre
#: and a focal length of one image width (about a 53° horizontal view, a typical CCTV zoom).
NOMINAL_FOCAL_IN_WIDTHS = 1.0


def with_nominal_lens(camera: dict[str, Any]) -> dict[str, Any]:
    """The site file's ``camera`` entry, given a nominal pinhole lens when it has no ``K`` (and its image size).

    Whatever ground calibration the camera has (``H``, ``point_pairs``, ``regions``) is left as it is:
    :func:`core.fusion.mapping.mapping_from_site_camera` fits the homography from the pairs with this
    lens, or says what is missing. (Before issue 17 only a camera with a stored ``H`` got the nominal
    lens, so one with point pairs alone was refused for a missing K.)
    """
    if camera.get("K") is not None or not camera.get("image_size"):
        return camera
    width, height = camera["image_size"]
    focal = NOMINAL_FOCAL_IN_WIDTHS * width
    return {
        **camera,
        "model": "pinhole",
        "dist": [0.0, 0.0, 0.0, 0.0, 0.0],
        "nominal_lens": True,
        "K": [[focal, 0.0, width / 2.0], [0.0, focal, height / 2.0], [0.0, 0.0, 1.0]],
    }
