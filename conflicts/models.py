"""Results of an analysis: road users' tracks, the conflicts between them, and reviews.

A study's tracks are replaced as a whole each time its analysis runs (they are derived data). Its
conflicts keep their identity across runs: a flag of the new run that is the same event as one of the
old (``core.measures.identity``) updates that row in place, so its primary key, URL and reviews stay; an
old flag that matches nothing is deleted and leaves a :class:`ConflictAlias` saying it is gone. Review
decisions are never deleted: each keeps a snapshot of the conflict it was made on; a decision whose
conflict is gone is listed on the study page until it matches a later run's event or is dismissed.
"""

from __future__ import annotations

import datetime as dt

from django.conf import settings
from django.db import models

from conflicts.clock import clock_text
from video_ingest.models import Study


class Track(models.Model):
    """One road user's trajectory summary; the time steps are in the study's trajectories file."""

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="tracks")
    track_id = models.CharField(max_length=64)  # text: imported trajectories may use any ids
    road_user_class = models.CharField(max_length=16)
    t_first = models.FloatField()
    t_last = models.FloatField()
    length_m = models.FloatField()
    mean_speed = models.FloatField()  # m/s
    cameras = models.CharField(max_length=300, blank=True)  # comma-separated camera names

    class Meta:
        ordering = ["study", "track_id"]
        constraints = [models.UniqueConstraint(fields=["study", "track_id"], name="track_id_unique_in_study")]
        indexes = [models.Index(fields=["study", "road_user_class"])]

    def __str__(self) -> str:
        return f"{self.road_user_class} {self.track_id}"


class Conflict(models.Model):
    """One row of the conflicts file (design.md); SSAM column names where they apply."""

    class Severity(models.TextChoices):
        SERIOUS = "serious", "Serious"
        CONFLICT = "conflict", "Conflict"
        INTERACTION = "interaction", "Interaction"

    class Review(models.TextChoices):
        UNREVIEWED = "unreviewed", "Not reviewed"
        CONFIRMED = "confirmed", "Confirmed"
        REJECTED = "rejected", "Rejected"

    class Listing(models.TextChoices):
        """Which list the analysis put the flag on (``core.measures.support``); only conflicts count in rates."""

        CONFLICT = "conflict", "Conflict"
        NEEDS_LOOK = "needs_look", "Needs a look"
        OVERLAP = "overlap", "Overlap (collision or tracking error)"

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="conflicts")
    conflict_id = models.CharField(max_length=100)  # "<first_id>-<second_id>-<frame>" from the measures
    t_min_ttc = models.FloatField(help_text="study clock, s")
    x = models.FloatField()
    y = models.FloatField()
    conflict_type = models.CharField(max_length=32)
    first_id = models.CharField(max_length=64)
    second_id = models.CharField(max_length=64)
    first_class = models.CharField(max_length=16)
    second_class = models.CharField(max_length=16)
    first_movement = models.CharField(max_length=32, blank=True)
    second_movement = models.CharField(max_length=32, blank=True)
    ttc = models.FloatField(null=True, blank=True)
    pet = models.FloatField(null=True, blank=True)
    max_s = models.FloatField(null=True, blank=True)
    delta_s = models.FloatField(null=True, blank=True)
    dr = models.FloatField(null=True, blank=True)
    max_d = models.FloatField(null=True, blank=True)
    severity = models.CharField(max_length=12, choices=Severity.choices)
    zone = models.CharField(max_length=100, blank=True)
    cameras = models.CharField(max_length=300, blank=True)
    review_status = models.CharField(max_length=12, choices=Review.choices, default=Review.UNREVIEWED)
    listing = models.CharField(max_length=12, choices=Listing.choices, default=Listing.CONFLICT)
    reason = models.TextField(blank=True, help_text="why a flag is not in the conflict table (empty for conflicts)")

    class Meta:
        ordering = ["study", "t_min_ttc"]
        constraints = [models.UniqueConstraint(fields=["study", "conflict_id"], name="conflict_id_unique_in_study")]
        indexes = [
            models.Index(fields=["study", "severity"]),
            models.Index(fields=["study", "conflict_type"]),
            models.Index(fields=["study", "review_status"]),
            models.Index(fields=["study", "listing"]),
        ]

    #: The measures' conflict types as an engineer says them.
    TYPE_WORDS = {
        "rear_end": "rear-end",
        "crossing": "crossing",
        "lane_change": "lane change",
        "head_on": "head-on",
        "left_turn": "left turn vs opposing",
        "sideswipe_opposite": "opposite-direction sideswipe",
        "pedestrian": "vehicle–pedestrian",
        "unclassified": "unclassified",
    }
    #: The only types a reviewer may give a conflict (the measures' ``CONFLICT_TYPES`` and ``unclassified``).
    KNOWN_TYPES = tuple(TYPE_WORDS)

    def __str__(self) -> str:
        return f"{self.conflict_type} {self.first_class}–{self.second_class} at {self.t_min_ttc:.1f} s"

    @property
    def type_in_words(self) -> str:
        """``rear-end``, ``vehicle–pedestrian``, …; a reviewer's own type as it was typed."""
        return type_words(self.conflict_type)


def type_words(kind: str) -> str:
    """A conflict type as an engineer says it (``head_on`` → ``head-on``); pages show these, CSVs the codes."""
    return Conflict.TYPE_WORDS.get(kind, kind.replace("_", " "))


class ReviewDecisionQuerySet(models.QuerySet["ReviewDecision"]):
    def unmatched(self) -> ReviewDecisionQuerySet:
        """Decisions whose conflict no later run matched, not dismissed (``study.review_decisions.unmatched``)."""
        return (
            self.filter(conflict__isnull=True, dismissed_at__isnull=True)
            .select_related("decided_by", "study")
            .order_by("decided_at", "id")
        )


class ReviewDecision(models.Model):
    """An engineer's decision on a conflict, with who and when; never deleted.

    ``last_conflict_pk`` is the conflict it was last attached to (kept when that conflict is gone, so the
    decisions of one event move together and its old URL can follow them); ``dismissed_*`` say who took an
    unmatched decision off the study page (it is still kept).
    """

    class Decision(models.TextChoices):
        CONFIRM = "confirm", "Confirmed"
        REJECT = "reject", "Rejected"
        RETYPE = "retype", "Type changed"
        NOTE = "note", "Note"
        RESET = "reset", "Reset to not reviewed"

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="review_decisions")
    # SET_NULL: a re-analysis replaces the conflict rows; the decision stays and is re-attached.
    conflict = models.ForeignKey(Conflict, on_delete=models.SET_NULL, null=True, blank=True, related_name="decisions")
    decision = models.CharField(max_length=8, choices=Decision.choices)
    new_type = models.CharField(max_length=32, blank=True)
    note = models.TextField(blank=True)
    snapshot = models.JSONField(help_text="The conflict as it was when decided.")
    decided_by = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+")
    decided_at = models.DateTimeField(auto_now_add=True)
    last_conflict_pk = models.PositiveBigIntegerField(null=True, blank=True)
    dismissed_at = models.DateTimeField(null=True, blank=True)
    dismissed_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, null=True, blank=True, related_name="+"
    )
    # An undo is a decision of its own (the one it takes back stays in the history): it names that one.
    undoes = models.ForeignKey("self", on_delete=models.PROTECT, null=True, blank=True, related_name="undone_by")

    objects = ReviewDecisionQuerySet.as_manager()

    class Meta:
        ordering = ["decided_at", "id"]
        indexes = [models.Index(fields=["study", "conflict", "dismissed_at"])]

    def __str__(self) -> str:
        return f"{self.get_decision_display()} by {self.decided_by} at {self.decided_at:%Y-%m-%d %H:%M}"

    @property
    def snapshot_clock(self) -> str:
        """The clock time of the conflict as it was decided (``HH:MM:SS``; the date after the first day)."""
        t = self.snapshot.get("t_min_ttc")
        if not isinstance(t, int | float):
            return "–"
        when = dt.datetime.combine(self.study.recorded_on, self.study.start_time) + dt.timedelta(seconds=float(t))
        return clock_text(when, self.study.recorded_on)

    @property
    def new_type_in_words(self) -> str:
        """The type a change of type gave, in words."""
        return type_words(self.new_type)

    @property
    def snapshot_type(self) -> str:
        """The conflict's type as it was decided, in words."""
        return type_words(str(self.snapshot.get("conflict_type", "")))


class ConflictAlias(models.Model):
    """A conflict's old primary key after a re-analysis found no event like it (or found it again later).

    ``conflict`` is where the old URL now leads (a decision of the gone conflict matched a later run's
    event), or None: the event is gone, and the old URL says so. ``last_pk`` is the key it last led to, so
    a chain of runs (gone, back as a new row, gone again, back) keeps every old URL leading to the event.
    ``snapshot`` is the conflict as it was when it went (what the old URL and its orphaned decisions show).
    """

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="conflict_aliases")
    old_pk = models.PositiveBigIntegerField(unique=True)
    last_pk = models.PositiveBigIntegerField()
    conflict = models.ForeignKey(Conflict, on_delete=models.SET_NULL, null=True, blank=True, related_name="aliases")
    snapshot = models.JSONField()
    retired_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        indexes = [models.Index(fields=["study", "last_pk"])]

    def __str__(self) -> str:
        return f"conflict {self.old_pk} → {self.conflict_id or 'gone'}"


def results_path(instance: StudyResults, filename: str) -> str:
    return f"studies/{instance.study_id}/results/{filename}"


class StudyResults(models.Model):
    """The files of a study's latest analysis (each written whole, then swapped in).

    * ``trajectories``: the trajectories CSV of design.md (one row per track per time step).
    * ``conflicts_csv``: the conflicts CSV (SSAM columns first), as computed (reviews are in the DB): the
      conflict table only.
    * ``needs_look_csv``, ``overlaps_csv``: the flags that are not conflicts (a bridged gap or implausible
      kinematics; TTC 0 or within ``contact_ttc_s`` of it), the same columns plus ``reason``
      (``core.measures.support``).
    * ``summary_csv``: counts by type, severity and period.
    * ``movements``: the movements learned from the trajectories (``core.measures.movements_to_json``): each
      lane of each approach × turn with its centreline, width and tracks; drawn on the overview's plan.
    * ``curves``: JSON ``{"conflicts": {"<conflict_id>": {"t": [s...], "ttc": [s or null...],
      "first_speed": [m/s...], "second_speed": [m/s...]}}}``, the TTC curve and speed profiles
      around each flag (every list), for the conflict pages.
    * ``counts_csv``: the turning-movement and crosswalk counts in 15-minute intervals, the counts file of
      design.md (``core.measures.counts``; ``interval_start`` as ISO local time); empty for an analysis made
      before the counts (run it again).
    """

    study = models.OneToOneField(Study, on_delete=models.CASCADE, related_name="results")
    trajectories = models.FileField(upload_to=results_path, max_length=500, blank=True)
    conflicts_csv = models.FileField(upload_to=results_path, max_length=500, blank=True)
    needs_look_csv = models.FileField(upload_to=results_path, max_length=500, blank=True)
    overlaps_csv = models.FileField(upload_to=results_path, max_length=500, blank=True)
    summary_csv = models.FileField(upload_to=results_path, max_length=500, blank=True)
    movements = models.FileField(upload_to=results_path, max_length=500, blank=True)
    curves = models.FileField(upload_to=results_path, max_length=500, blank=True)
    counts_csv = models.FileField(upload_to=results_path, max_length=500, blank=True)
    tracking_fingerprint = models.CharField(max_length=64, blank=True)
    conflicts_fingerprint = models.CharField(max_length=64, blank=True)
    updated_at = models.DateTimeField(auto_now=True)

    def __str__(self) -> str:
        return f"results of {self.study}"


def evidence_path(instance: ConflictEvidence, filename: str) -> str:
    return f"studies/{instance.study_id}/evidence/{filename}"


class ConflictEvidence(models.Model):
    """One camera's annotated video of one conflict (±3 s around the minimum TTC, WebM).

    Keyed by the conflict's stable ``conflict_id`` (a re-analysis replaces the Conflict rows);
    ``fingerprint`` says what it was rendered from (clip, detections, trajectories, conflict),
    so pages show it only while it still matches and the evidence stage re-renders it otherwise.
    ``t_from``/``t_to`` are study-clock seconds: every camera's evidence of a conflict covers
    the same window at the same frame times, so the page plays them in step.
    """

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="evidence")
    conflict_key = models.CharField(max_length=100)
    camera = models.CharField(max_length=100)
    clip = models.ForeignKey("video_ingest.Clip", on_delete=models.CASCADE, related_name="evidence")
    video = models.FileField(upload_to=evidence_path, max_length=500)
    t_from = models.FloatField()
    t_to = models.FloatField()
    fps = models.FloatField()
    frames = models.PositiveIntegerField()
    frames_with_video = models.PositiveIntegerField()
    frames_with_detections = models.PositiveIntegerField()
    fingerprint = models.CharField(max_length=64)
    created_at = models.DateTimeField(auto_now=True)

    class Meta:
        ordering = ["study", "conflict_key", "camera"]
        constraints = [
            models.UniqueConstraint(fields=["study", "conflict_key", "camera"], name="evidence_unique_per_camera")
        ]

    def __str__(self) -> str:
        return f"evidence of {self.conflict_key} from {self.camera}"


class SiteMovement(models.Model):
    """One movement (a lane of an approach × turn) of a site, learned from all its analysed studies.

    The measures stage puts each study's tracks on the site's movements when it has any
    (``core.measures.assign_movements``), else learns them from the study alone. The engineer may rename a
    movement, change its width or delete it; learning again keeps the names of the paths that follow an
    old one (``core.measures.carry_names``). ``centreline`` is ``[[x, y], ...]`` plan metres in the
    direction of travel.
    """

    site = models.ForeignKey("calibration.Site", on_delete=models.CASCADE, related_name="movements")
    name = models.CharField(max_length=32)  # the conflicts' first_movement / second_movement
    label = models.CharField(max_length=32)  # approach of entry and turn: "EB left"
    centreline = models.JSONField()
    width_m = models.FloatField()
    n_tracks = models.PositiveIntegerField()
    n_studies = models.PositiveIntegerField()
    learned_at = models.DateTimeField()

    class Meta:
        ordering = ["site", "label", "name"]
        constraints = [models.UniqueConstraint(fields=["site", "name"], name="movement_name_unique_in_site")]

    def __str__(self) -> str:
        return f"{self.name} at {self.site}"


class StudyCountSummary(models.Model):
    """A study's counts kept in the database, so a site's pages add up many studies without reading a file.

    Written by the measures stage in the transaction that swaps in the analysis's files
    (``conflicts.site_summaries.summary_store``); ``counts_file`` is the name of the counts file it was built
    from, so a summary whose results' counts file has changed since is known to be stale and built again (as is
    a missing one, for an analysis made before the summaries: on the site's counts page, from its counts file).
    The conflicts are not copied: review changes them, and the site page adds them up from their own rows.
    ``observed_s`` is the seconds observed (the sum of the intervals' ``interval_s``), ``interval_s`` the
    interval length (the stage's 15 minutes).
    """

    study = models.OneToOneField(Study, on_delete=models.CASCADE, related_name="count_summary")
    counts_file = models.CharField(max_length=500)
    interval_s = models.FloatField()
    observed_s = models.FloatField()
    built_at = models.DateTimeField(auto_now=True)

    def __str__(self) -> str:
        return f"counts summary of {self.study}"


class StudyCountRow(models.Model):
    """One row of a study's counts file (design.md): the road users of one class counted on one approach ×
    movement (or one crosswalk × direction: ``crosswalk:<name>:<direction>``, approach empty) in one interval
    starting ``interval_start`` seconds on the study clock, of which ``interval_s`` seconds were observed; zeros
    included, as in the file."""

    summary = models.ForeignKey(StudyCountSummary, on_delete=models.CASCADE, related_name="rows")
    interval_start = models.FloatField(help_text="study clock, s")
    interval_s = models.FloatField()
    approach = models.CharField(max_length=100, blank=True)
    movement = models.CharField(max_length=220)
    road_user_class = models.CharField(max_length=16)
    count = models.PositiveIntegerField()

    class Meta:
        indexes = [models.Index(fields=["summary", "interval_start"])]

    def __str__(self) -> str:
        return f"{self.count} {self.road_user_class} {self.approach} {self.movement} at {self.interval_start:g} s"


class StudyCrossings(models.Model):
    """A study's pedestrian crossings of the roadway (``core.behaviour``: the crossings file's rows) kept in the
    database, so that a site's page adds up the hot spots of many studies without reading their trajectories.

    Built on the first page that needs it (``conflicts.crossing_services``) from the results' trajectories file,
    whose name is ``trajectories_file``, and the site's zones, whose digest is ``zones_digest``: when either has
    changed since (a new analysis, zones drawn again) it is stale and built again. ``rows`` is a list of rows in
    the order of ``core.behaviour.ALL_COLUMNS``.
    """

    study = models.OneToOneField(Study, on_delete=models.CASCADE, related_name="crossings")
    trajectories_file = models.CharField(max_length=500)
    zones_digest = models.CharField(max_length=64)
    rows = models.JSONField(default=list)
    built_at = models.DateTimeField(auto_now=True)

    def __str__(self) -> str:
        return f"crossings of {self.study}"
