"""Pure geometry for camera calibration (numpy + OpenCV only; no Django).

Image coordinates are raw-frame pixels (x right, y down, origin at the top-left pixel corner);
plan coordinates are metres (x east, y north). Homographies map *undistorted* pixels to plan
metres. Expected failures (bad parameters, degenerate points, a fit that fails) raise a
:class:`GeometryError`, the geometry's :class:`core.problems.CoreError`; points that cannot be
mapped are NaN rows.
"""

from .accuracy import (
    ErrorMap,
    GroundView,
    ModelComparison,
    compare_ground_models,
    evaluate_error_map,
    ground_homography,
    look_at,
    monte_carlo_error_map,
    project_ground,
    render_error_map_png,
    simulate_calibration,
    view_of_area,
)
from .camera import (
    CameraKind,
    CameraModel,
    GeometryError,
    as_points,
    distort_points,
    undistort_points,
    validate_camera,
)
from .homography import (
    HomographyFit,
    RegionHomographies,
    RegionHomography,
    apply_homography,
    assign_regions,
    fit_homography,
    image_to_plan,
    image_to_plan_by_region,
    plan_to_image,
    points_in_polygon,
)
from .intrinsics import (
    CalibrationReport,
    DroppedView,
    board_object_points,
    calibrate_from_corners,
    calibrate_from_images,
    detect_corners,
    find_outlier_views,
    load_intrinsics,
)
from .plan import apply_plan_transform, pixel_to_plan_from_distance, pixel_to_plan_from_latlon
from .plumb_line import PlumbLineFit, fit_plumb_line, focal_from_hfov, straightness_px
from .pose import (
    GroundModel,
    GroundModelFit,
    PoseFit,
    choose_ground_model,
    fit_ground_model,
    fit_pose,
    pose_homography,
    pose_image_to_plan,
    pose_plan_to_image,
)
from .regions import RegionFit, check_region, fit_regions, image_to_plan_with_regions, region_members

__all__ = [
    "CalibrationReport",
    "CameraKind",
    "CameraModel",
    "DroppedView",
    "ErrorMap",
    "GeometryError",
    "GroundModel",
    "GroundModelFit",
    "GroundView",
    "HomographyFit",
    "ModelComparison",
    "PlumbLineFit",
    "PoseFit",
    "RegionFit",
    "RegionHomographies",
    "RegionHomography",
    "apply_homography",
    "apply_plan_transform",
    "as_points",
    "assign_regions",
    "board_object_points",
    "calibrate_from_corners",
    "calibrate_from_images",
    "check_region",
    "choose_ground_model",
    "compare_ground_models",
    "detect_corners",
    "distort_points",
    "evaluate_error_map",
    "find_outlier_views",
    "fit_ground_model",
    "fit_homography",
    "fit_plumb_line",
    "fit_pose",
    "fit_regions",
    "focal_from_hfov",
    "ground_homography",
    "image_to_plan",
    "image_to_plan_by_region",
    "image_to_plan_with_regions",
    "load_intrinsics",
    "look_at",
    "monte_carlo_error_map",
    "pixel_to_plan_from_distance",
    "pixel_to_plan_from_latlon",
    "plan_to_image",
    "points_in_polygon",
    "pose_homography",
    "pose_image_to_plan",
    "pose_plan_to_image",
    "project_ground",
    "region_members",
    "render_error_map_png",
    "simulate_calibration",
    "straightness_px",
    "undistort_points",
    "validate_camera",
    "view_of_area",
]
