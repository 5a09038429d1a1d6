"""Writes for sites, cameras, zones and the plan; site-file import and export."""

from __future__ import annotations

import os
from typing import Any

import cv2
import numpy as np
from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.core.files.uploadedfile import UploadedFile
from django.db import transaction

from accounts.models import Team
from calibration import limits
from calibration.input_errors import as_validation_error
from calibration.models import Camera, Site, Zone
from calibration.plan_image import check_plan_image
from calibration.plan_view import normalise_deg, north_in_image_deg
from calibration.site_file import (
    CameraSpec,
    PointPair,
    RegionSpec,
    SiteFileError,
    SiteSpec,
    ZoneSpec,
    parse_site_file,
    site_file_dict,
)
from core.geometry.camera import CameraModel, GeometryError
from core.geometry.homography import image_to_plan
from core.geometry.plan import metres_per_pixel, pixel_to_plan_from_distance, pixel_to_plan_from_latlon


@transaction.atomic
def site_create(
    *,
    team: Team,
    name: str,
    description: str = "",
    camera_names: list[str] | None = None,
    plan_image: UploadedFile | None = None,
    created_by: User | None = None,
) -> Site:
    """Create a site and its cameras in one transaction (all or nothing).

    Names are at most :data:`~calibration.limits.MAX_NAME_CHARS` characters without control characters,
    and a site has at most :data:`~calibration.limits.MAX_CAMERAS` cameras.
    """
    name = _clean_name(name, "The site name", "name")
    if not name:
        raise ValidationError({"name": "Give the site a name, e.g. the two streets that cross."})
    if len(camera_names or []) > limits.MAX_CAMERAS:
        raise ValidationError({"cameras": f"A site has at most {limits.MAX_CAMERAS} cameras."})
    if Site.objects.filter(team=team, name=name).exists():
        raise ValidationError({"name": f"Your team already has a site called {name!r}."})
    if plan_image is not None:
        problem = check_plan_image(plan_image.read())
        plan_image.seek(0)
        if problem:
            raise ValidationError({"plan_image": problem})
    site = Site.objects.create(team=team, name=name, description=description, created_by=created_by)
    if plan_image is not None:
        site.plan_image.save(plan_image.name or "plan.png", plan_image, save=True)
    for camera_name in camera_names or []:
        camera_create(site=site, name=camera_name)
    return site


def _clean_name(value: Any, what: str, field: str | None = None) -> str:
    """``value`` as a name (:func:`calibration.limits.name`); a ``ValidationError`` (on ``field``) if not."""
    with as_validation_error(field=field):
        return limits.name(value, what)


def camera_create(*, site: Site, name: str, lens: str = Camera.Lens.PINHOLE) -> Camera:
    name = _clean_name(name, "The camera name", "name")
    if not name:
        raise ValidationError({"name": "Give the camera a name, e.g. its pole or direction."})
    if Camera.objects.filter(site=site, name=name).exists():
        raise ValidationError({"name": f"{site.name} already has a camera called {name!r}."})
    if Camera.objects.filter(site=site).count() >= limits.MAX_CAMERAS:
        raise ValidationError({"name": f"{site.name} has {limits.MAX_CAMERAS} cameras, the most a site may have."})
    if lens not in Camera.Lens.values:
        raise ValidationError({"lens": f"Unknown lens type {limits.shown(lens)}."})
    return Camera.objects.create(site=site, name=name, lens=lens)


def camera_image_size(camera: Camera) -> tuple[int, int] | None:
    """(width, height) in pixels, known once a clip of the camera has been validated."""
    if camera.image_width and camera.image_height:
        return camera.image_width, camera.image_height
    return None


def camera_model_of(camera: Camera) -> CameraModel | None:
    """The camera's lens model, or None when it has no intrinsics (an ideal pinhole)."""
    if camera.K is None or not camera.image_width or not camera.image_height:
        return None
    try:
        return CameraModel.create(camera.lens, camera.K, camera.dist or [], (camera.image_width, camera.image_height))
    except GeometryError:
        return None


def homography_rms_over_pairs(camera: Camera) -> float | None:
    """RMS distance (m) between where ``camera.H`` puts each pair's image point and its plan point; None
    without an H, without pairs, or when no pair maps onto the ground (all beyond the horizon)."""
    if camera.H is None or not camera.point_pairs:
        return None
    image = np.asarray([p["image"] for p in camera.point_pairs], dtype=np.float64)
    plan = np.asarray([p["plan"] for p in camera.point_pairs], dtype=np.float64)
    try:
        mapped = image_to_plan(camera_model_of(camera), camera.H, image)
    except (GeometryError, ValueError):
        return None
    errors = np.linalg.norm(mapped - plan, axis=1)
    errors = errors[np.isfinite(errors)]
    return float(np.sqrt(np.mean(errors**2))) if errors.size else None


def site_plan_scale_set(
    *,
    site: Site,
    p1_px: Any,
    p2_px: Any,
    distance_m: Any = None,
    latlon1: Any = None,
    latlon2: Any = None,
) -> Site:
    """Give the plan image its scale: two points and their distance, or two points with lat/lon.

    The values may come straight from a JSON body: points are ``[x, y]`` of finite numbers, the
    distance a number or numeric text (empty: not given), each lat/lon ``[lat, lon]`` or null.
    """
    if not site.plan_image:
        raise ValidationError("Upload the plan image before giving its scale.")
    with as_validation_error():
        p1, p2 = limits.point(p1_px, "The first point"), limits.point(p2_px, "The second point")
        distance = limits.optional_number(distance_m, "The distance")
        ll1 = limits.point(latlon1, "The first latitude/longitude") if latlon1 is not None else None
        ll2 = limits.point(latlon2, "The second latitude/longitude") if latlon2 is not None else None
    try:
        if ll1 is not None and ll2 is not None:
            matrix = pixel_to_plan_from_latlon(p1, p2, (ll1[0], ll1[1]), (ll2[0], ll2[1]))
            note = f"two points at {ll1[0]:.6f}, {ll1[1]:.6f} and {ll2[0]:.6f}, {ll2[1]:.6f}"
        elif distance is not None:
            height = plan_image_size(site)[1]
            matrix = pixel_to_plan_from_distance(p1, p2, distance, height)
            note = f"two points {distance:g} m apart, north up"
        else:
            raise ValidationError("Give the distance between the two points, or the latitude/longitude of both.")
    except GeometryError as exc:
        raise ValidationError(exc.message) from exc
    site.plan_pixel_to_plan = matrix.tolist()
    site.plan_scale_note = f"{note}; {metres_per_pixel(matrix) * 100:.2f} cm per pixel"
    site.save(update_fields=["plan_pixel_to_plan", "plan_scale_note"])
    return site


def site_plan_rotation_set(*, site: Site, rotation_deg: Any = None, north_up: bool = False) -> Site:
    """Turn the plan on the pages: by ``rotation_deg`` degrees clockwise (a number or numeric text), or, with
    ``north_up``, by what puts north up (known once the plan has its scale). Only the display changes."""
    if north_up:
        turn = north_in_image_deg(site.plan_pixel_to_plan)
        if turn is None:
            raise ValidationError("Give the plan its scale first: north is known from it.")
        degrees = -turn
    else:
        with as_validation_error():
            given = limits.optional_number(rotation_deg, "The plan's rotation")
        if given is None:
            raise ValidationError("Give the plan's rotation in degrees, clockwise (e.g. 90).")
        degrees = given
    site.plan_rotation_deg = normalise_deg(degrees)
    site.save(update_fields=["plan_rotation_deg"])
    return site


def plan_image_size(site: Site) -> tuple[int, int]:
    """(width, height) of the site's plan image in pixels."""
    with site.plan_image.open("rb") as handle:
        image = cv2.imdecode(np.frombuffer(handle.read(), np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValidationError("The plan image cannot be read; upload it again.")
    return int(image.shape[1]), int(image.shape[0])


def site_plan_image_set(*, site: Site, plan_image: UploadedFile) -> Site:
    """Set or replace the plan image. A replaced image's scale no longer holds, so it is cleared;
    a first image keeps a scale imported with the site file (it was given for this image)."""
    problem = check_plan_image(plan_image.read())
    plan_image.seek(0)
    if problem:
        raise ValidationError({"plan_image": problem})
    old = site.plan_image.name
    site.plan_image.save(plan_image.name or "plan.png", plan_image, save=False)
    if old:
        site.plan_pixel_to_plan = None
        site.plan_scale_note = ""
    site.save()
    if old and old != site.plan_image.name:
        site.plan_image.storage.delete(old)
    return site


def zone_save(*, site: Site, name: Any, kind: Any, polygon: Any, zone_id: int | None = None) -> Zone:
    """Create or (with ``zone_id``) replace a zone: a name, a kind of ``Zone.Kind``, and a polygon of 3 to
    :data:`~calibration.limits.MAX_POLYGON_POINTS` finite [x, y] points in plan metres; a site has at most
    :data:`~calibration.limits.MAX_ZONES` zones."""
    name = _clean_name(name, "The zone name")
    if not name:
        raise ValidationError("Give the zone a name, e.g. 'Crosswalk north' or 'EB'.")
    if not isinstance(kind, str) or kind not in Zone.Kind.values:
        raise ValidationError(f"Zone kind must be one of {', '.join(Zone.Kind.values)}.")
    if zone_id is not None and (isinstance(zone_id, bool) or not isinstance(zone_id, int)):
        raise ValidationError("A zone's id is a whole number (leave it out for a new zone).")
    with as_validation_error(prefix="A zone is a polygon of at least 3 points on the plan."):
        points = limits.points(polygon, "The zone's polygon", at_least=3)
    if Zone.objects.filter(site=site, name=name).exclude(pk=zone_id or 0).exists():
        raise ValidationError(f"{site.name} already has a zone called {name!r}.")
    zone = Zone.objects.filter(site=site, pk=zone_id).first() if zone_id else None
    if zone is None and Zone.objects.filter(site=site).count() >= limits.MAX_ZONES:
        raise ValidationError(f"{site.name} has {limits.MAX_ZONES} zones, the most a site may have.")
    zone = zone or Zone(site=site)
    zone.name, zone.kind, zone.polygon = name, kind, points
    zone.save()
    return zone


def zone_delete(*, zone: Zone) -> None:
    zone.delete()


def site_export(*, site: Site) -> dict[str, Any]:
    """The site file (design.md) of everything calibrated at ``site``."""
    cameras = [
        CameraSpec(
            name=camera.name,
            model=camera.lens,
            image_size=camera_image_size(camera),
            K=camera.K,
            dist=list(camera.dist or []),
            point_pairs=[PointPair(tuple(p["image"]), tuple(p["plan"])) for p in camera.point_pairs],
            H=camera.H,
            rois=[[tuple(point) for point in roi] for roi in camera.rois],
            ground_model=camera.ground_model,
            regions=[RegionSpec(r["name"], [tuple(p) for p in r["polygon"]], r.get("H")) for r in camera.regions],
        )
        for camera in site.cameras.all()
    ]
    spec = SiteSpec(
        name=site.name,
        plan_image=os.path.basename(site.plan_image.name or ""),
        pixel_to_plan=site.plan_pixel_to_plan,
        cameras=cameras,
        zones=[ZoneSpec(z.name, z.kind, [tuple(p) for p in z.polygon]) for z in site.zones.all()],
    )
    return site_file_dict(spec)


@transaction.atomic
def site_import(
    *,
    team: Team,
    data: Any,
    plan_image: UploadedFile | None = None,
    created_by: User | None = None,
    name: str | None = None,
) -> Site:
    """Create a site from a site file (and its plan image); all or nothing."""
    try:
        spec = parse_site_file(data)
    except SiteFileError as exc:
        raise ValidationError(exc.message) from exc
    site = site_create(team=team, name=name or spec.name, plan_image=plan_image, created_by=created_by)
    site.plan_pixel_to_plan = spec.pixel_to_plan
    site.plan_scale_note = ""
    if spec.pixel_to_plan is not None:
        site.plan_scale_note = "imported from a site file" + (
            "" if plan_image is not None else f" (upload {spec.plan_image or 'its plan image'} to see it)"
        )
    site.save(update_fields=["plan_pixel_to_plan", "plan_scale_note"])
    for camera_spec in spec.cameras:
        camera = camera_create(site=site, name=camera_spec.name, lens=camera_spec.model)
        if camera_spec.image_size:
            camera.image_width, camera.image_height = camera_spec.image_size
        camera.K, camera.dist = camera_spec.K, camera_spec.dist
        camera.intrinsics_source = "imported from a site file" if camera_spec.K else ""
        camera.point_pairs = [{"image": list(p.image), "plan": list(p.plan)} for p in camera_spec.point_pairs]
        camera.H = camera_spec.H
        # The file's H is kept as it is (it may be better than a refit: the demo's is the rendering camera's
        # own), but its error over the file's pairs is measured here: without it the site page has no RMS.
        camera.homography_rms_m = homography_rms_over_pairs(camera)
        camera.rois = [[list(point) for point in roi] for roi in camera_spec.rois]
        camera.ground_model = camera_spec.ground_model
        camera.regions = [
            {"name": r.name, "polygon": [list(p) for p in r.polygon], "H": r.H} for r in camera_spec.regions
        ]
        camera.save()
    for zone in spec.zones:
        zone_save(site=site, name=zone.name, kind=zone.kind, polygon=[list(p) for p in zone.polygon])
    return site
