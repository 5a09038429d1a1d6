"""A stored study whose pedestrian looks toward the car before stepping into its path (attention pages)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from django.core.files.base import ContentFile

from conflicts.models import StudyResults
from tests.results_factory import ROAD_USERS, build_results, trajectories_frame

#: Person 1 walks north along x = 10 from y = 2 at 1.4 m/s (t = 0-14 s); car 2 drives east along y = 10 from
#: x = -30 at 8 m/s from t = 3 s, so the person steps into its path (y >= 8.6) at t = 4.71 s (step 4.8 s).
ROAD_USERS_CROSSING = [("2", "car", 3.0, 7.0, -30.0, 10.0, 8.0, 0.0) if r[0] == "2" else r for r in ROAD_USERS]
#: The head turns toward the car (west, 180°) from 3.0 s to 4.0 s: 0.8 s before stepping out.
LOOK_FROM_S, LOOK_TO_S, ENTRY_S = 3.0, 4.0, 4.8


def frame_with_orientation(*, looks: bool = True) -> pd.DataFrame:
    frame = trajectories_frame(ROAD_USERS_CROSSING)
    person = (frame["class"] == "person").to_numpy()
    t = frame["t"].to_numpy()
    looking = person & looks & (t >= LOOK_FROM_S) & (t <= LOOK_TO_S)
    frame["body_heading_deg"] = np.where(person, frame["heading_deg"], np.nan)
    frame["head_heading_deg"] = np.where(looking, 180.0, frame["body_heading_deg"])
    frame["orientation_conf"] = np.where(person, 0.9, np.nan)
    return frame


def build_attention_results(study, *, orientation: bool = True, looks: bool = True) -> StudyResults:
    """:func:`tests.results_factory.build_results` with the crossing car and (optionally) orientation columns."""
    results = StudyResults.objects.filter(study=study).first() or build_results(study)
    frame = frame_with_orientation(looks=looks) if orientation else trajectories_frame(ROAD_USERS_CROSSING)
    results.trajectories.delete(save=False)
    results.trajectories.save("trajectories.csv", ContentFile(frame.to_csv(index=False).encode()), save=True)
    return results
