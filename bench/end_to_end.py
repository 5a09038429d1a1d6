"""From clips to conflicts for the demo study: wall time, camera-frames/s, time per stage, and the
ratio to the perception-only limit, measured in the same run (real models, real decoding).

Each run starts from an empty database and media folder (a temporary ``APP_VAR_DIR``): the demo
study is loaded and validated; then, in this order,

1. **perception alone** — the detection stage's own code (``core.perception.detect_clip`` with
   the study's stride and each camera's ROIs) over every clip, one after the other in one process,
   models loaded once: the limit, since the models are the expensive part;
2. **the whole analysis** — press "Analyse": a real ``celery worker`` (``--concurrency 1`` by
   default, the same cores as step 1) runs detection, fusion and tracking, the safety measures and
   the video evidence, with the Job rows as the record of each stage's time.

Targets: from clips to conflicts the analysis costs at most 15 % more than perception alone (issue 8);
the whole analysis, with the video evidence of its ``EVIDENCE_AUTO_CONFLICTS`` most severe conflicts (the
last stage, also on its own line), at most 30 % more (issue 17; the other conflicts' evidence is rendered
when their page is first opened, outside the analysis).

    .venv/bin/python bench/end_to_end.py [--stride N] [--concurrency 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from workers import celery_worker  # bench/workers.py (bench/ is on the path when run as a script)

REPO = Path(__file__).resolve().parent.parent

DRIVER = """
import json, time, django
django.setup()
from django.core.management import call_command
call_command("migrate", verbosity=0)
from django.db import transaction
from worker.demo import demo_load
from video_ingest.models import Clip, Study
from config.storage import local_path
from worker.analysis import analysis_start
from jobs.models import Job
from video_ingest.models import DetectionsFile
from core.perception import PipelineConfig, detect_clip, load_models
from worker.stages.detect import models_dir

def wait(ids):
    while Job.objects.filter(pk__in=ids).exclude(state__in=["succeeded", "failed", "rejected"]).exists():
        time.sleep(0.2)

result = demo_load()
study = Study.objects.get(pk=result.study.pk)
if STRIDE:
    Study.objects.filter(pk=study.pk).update(detection_stride=STRIDE)
    study.refresh_from_db()
wait([j.pk for j in result.jobs])
clips = list(Clip.objects.filter(study=study).select_related("camera"))
assert clips and all(c.status == "valid" for c in clips), [(c.original_name, c.status) for c in clips]

config = PipelineConfig(models_dir=models_dir())
models = load_models(config)
start = time.monotonic()
frames = 0
for clip in clips:
    with local_path(clip.file) as path:
        for _ in detect_clip(path, clip.camera.name, stride=study.detection_stride, rois=clip.camera.rois or None,
                             t_offset=clip.start_offset_s, fps=clip.fps, config=config, models=models):
            frames += 1
perception_s = time.monotonic() - start

start = time.monotonic()
with transaction.atomic():
    parent = analysis_start(study=study, user=None)
wait([parent.pk])
analysis_s = time.monotonic() - start
parent.refresh_from_db()
assert parent.state == "succeeded", parent.error
stages = {}
for job in parent.children.all():
    stages.setdefault(job.get_kind_display(), 0.0)
    stages[job.get_kind_display()] += (job.finished_at - job.started_at).total_seconds()
detected = sum(DetectionsFile.objects.filter(clip__study=study).values_list("frame_count", flat=True))
print("RESULT", json.dumps({"perception_s": perception_s, "analysis_s": analysis_s, "frames": frames,
                            "detected_frames": detected, "clips": len(clips), "stages": stages,
                            "conflicts": study.conflicts.count(), "tracks": study.tracks.count()}))
"""


def run(stride: int, concurrency: int) -> dict[str, object]:
    var_dir = tempfile.mkdtemp(prefix="bench-e2e-")
    env = {**os.environ, "APP_VAR_DIR": var_dir, "DJANGO_SETTINGS_MODULE": "config.settings"}
    with celery_worker(env, concurrency):
        done = subprocess.run(
            [sys.executable, "-c", DRIVER.replace("STRIDE", str(stride))],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
        )
    if done.returncode != 0:
        raise SystemExit(f"the benchmark driver failed:\n{done.stderr[-4000:]}")
    line = next(line for line in done.stdout.splitlines() if line.startswith("RESULT"))
    return dict(json.loads(line.split(" ", 1)[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stride", type=int, default=0, help="detection stride (0: the demo study's own)")
    parser.add_argument("--concurrency", type=int, default=1)
    args = parser.parse_args()
    r = run(args.stride, args.concurrency)
    perception, analysis = float(r["perception_s"]), float(r["analysis_s"])  # type: ignore[arg-type]
    frames = int(r["frames"])  # type: ignore[call-overload]
    print(
        f"{r['clips']} clips, {frames} camera-frames through the models; {r['tracks']} tracks, "
        f"{r['conflicts']} conflicts"
    )
    print("| run | wall (s) | camera-frames/s | ÷ perception alone |")
    print("| --- | ---: | ---: | ---: |")
    print(f"| perception alone (the limit) | {perception:.1f} | {frames / perception:.1f} | 1.00 |")
    print(
        f"| whole analysis, {args.concurrency} worker process(es) | {analysis:.1f} | {frames / analysis:.1f} | "
        f"{analysis / perception:.2f} |"
    )
    stages = dict(r["stages"])  # type: ignore[call-overload]
    evidence = float(stages.get("Video evidence", 0.0))
    print(
        f"| clips to conflicts (the analysis without its video-evidence stage) | {analysis - evidence:.1f} | "
        f"{frames / (analysis - evidence):.1f} | {(analysis - evidence) / perception:.2f} |"
    )
    print("\n| stage | job time (s) | share of the analysis wall time |")
    print("| --- | ---: | ---: |")
    for name, seconds in stages.items():
        print(f"| {name} | {seconds:.1f} | {100 * seconds / analysis:.0f} % |")
    busy = sum(stages.values())
    print(
        f"| queueing and hand-over between stages | {max(0.0, analysis - busy):.1f} | "
        f"{100 * max(0.0, analysis - busy) / analysis:.0f} % |"
    )


if __name__ == "__main__":
    main()
