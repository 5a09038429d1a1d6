from django.contrib import admin

from conflicts.models import Conflict, ReviewDecision, Track


@admin.register(Track)
class TrackAdmin(admin.ModelAdmin):
    list_display = ["track_id", "study", "road_user_class", "t_first", "t_last", "mean_speed", "cameras"]
    list_filter = ["road_user_class", "study"]


class DecisionInline(admin.TabularInline):
    model = ReviewDecision
    extra = 0
    readonly_fields = ("decision", "new_type", "note", "decided_by", "decided_at")
    fields = readonly_fields


@admin.register(Conflict)
class ConflictAdmin(admin.ModelAdmin):
    list_display = [
        "conflict_id",
        "study",
        "t_min_ttc",
        "conflict_type",
        "first_class",
        "second_class",
        "ttc",
        "pet",
        "severity",
        "review_status",
    ]
    list_filter = ["severity", "conflict_type", "review_status", "study"]
    inlines = [DecisionInline]


@admin.register(ReviewDecision)
class ReviewDecisionAdmin(admin.ModelAdmin):
    list_display = ["study", "conflict", "decision", "decided_by", "decided_at"]
    readonly_fields = ["snapshot"]
