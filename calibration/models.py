"""A site is one intersection; its cameras are calibrated once and reused by every study."""

from __future__ import annotations

from django.conf import settings
from django.db import models

from accounts.models import Team


def plan_image_path(instance: Site, filename: str) -> str:
    return f"sites/{instance.team_id}/plan/{filename}"


class Site(models.Model):
    team = models.ForeignKey(Team, on_delete=models.PROTECT, related_name="sites")
    name = models.CharField(max_length=200)
    description = models.TextField(blank=True)
    # An aerial photo or drawing of the intersection; its pixel↔metre transform comes with
    # calibration (see design.md, "Plan").
    plan_image = models.FileField(upload_to=plan_image_path, blank=True)
    # 3×3 matrix taking plan-image pixels (x right, y down) to plan metres (x east, y north);
    # null until the user gives the plan's scale.
    plan_pixel_to_plan = models.JSONField(null=True, blank=True)
    plan_scale_note = models.CharField(max_length=300, blank=True)
    # How the plan image is turned on the pages, degrees clockwise in [0, 360) (north is not always up on a
    # photo or a drawing); only the display: plan metres do not depend on it (calibration/plan_view.py).
    plan_rotation_deg = models.FloatField(default=0.0)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["name"]
        constraints = [models.UniqueConstraint(fields=["team", "name"], name="site_name_unique_in_team")]

    def __str__(self) -> str:
        return self.name


class Camera(models.Model):
    class Lens(models.TextChoices):
        PINHOLE = "pinhole", "Standard (pinhole with distortion)"
        FISHEYE = "fisheye", "Fisheye"

    class GroundModel(models.TextChoices):
        HOMOGRAPHY = "homography", "Homography"
        POSE = "pose", "Camera pose"

    site = models.ForeignKey(Site, on_delete=models.CASCADE, related_name="cameras")
    name = models.CharField(max_length=100)
    description = models.CharField(max_length=300, blank=True)
    lens = models.CharField(max_length=10, choices=Lens.choices, default=Lens.PINHOLE)
    # Set from the first valid clip; later clips of this camera must have the same size,
    # because the calibration is in pixels of this size.
    image_width = models.PositiveIntegerField(null=True, blank=True)
    image_height = models.PositiveIntegerField(null=True, blank=True)
    # Intrinsics (null K = not calibrated: treated as an ideal pinhole, no lens correction).
    K = models.JSONField(null=True, blank=True)
    dist = models.JSONField(default=list, blank=True)
    intrinsics_source = models.CharField(max_length=200, blank=True)
    intrinsics_rms_px = models.FloatField(null=True, blank=True)
    # Clicked pairs [{"image": [u, v] raw px, "plan": [x, y] metres}], and the homography fitted
    # from them (undistorted px → plan metres); null while fewer than 4 usable pairs.
    point_pairs = models.JSONField(default=list, blank=True)
    H = models.JSONField(null=True, blank=True)
    homography_rms_m = models.FloatField(null=True, blank=True)
    # Which model gave H: the 8-DOF homography, or the 6-DOF camera pose fitted from the same pairs
    # with the known intrinsics (then H is the pose's ground homography); see docs/calibration.md.
    ground_model = models.CharField(max_length=12, choices=GroundModel.choices, default=GroundModel.HOMOGRAPHY)
    # Homography regions: [{"name", "polygon": [[u, v], ...] raw px, "H": 3×3 or null, "rms_m"}]. A
    # pair belongs to every region containing its image point; each region's H is fitted on those.
    regions = models.JSONField(default=list, blank=True)
    # Regions of interest: polygons in raw image pixels; perception keeps what falls inside.
    rois = models.JSONField(default=list, blank=True)

    class Meta:
        ordering = ["site", "name"]
        constraints = [models.UniqueConstraint(fields=["site", "name"], name="camera_name_unique_in_site")]

    def __str__(self) -> str:
        return f"{self.site.name} / {self.name}"


class Zone(models.Model):
    """A named area of the plan used by later stages (conflict location, vehicle movements)."""

    class Kind(models.TextChoices):
        CROSSWALK = "crosswalk", "Crosswalk"
        SIDEWALK = "sidewalk", "Sidewalk / curb"
        ROADWAY = "roadway", "Roadway"
        APPROACH = "approach", "Approach"

    site = models.ForeignKey(Site, on_delete=models.CASCADE, related_name="zones")
    name = models.CharField(max_length=100)
    kind = models.CharField(max_length=10, choices=Kind.choices)
    polygon = models.JSONField(help_text="[[x, y], ...] in plan metres")

    class Meta:
        ordering = ["site", "kind", "name"]
        constraints = [models.UniqueConstraint(fields=["site", "name"], name="zone_name_unique_in_site")]

    def __str__(self) -> str:
        return f"{self.name} ({self.kind})"
