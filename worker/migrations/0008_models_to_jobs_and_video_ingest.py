# By hand (issue 13): Job moved to the jobs app and the detections models to video_ingest; their tables stay
# (see jobs 0001 and video_ingest 0003), so they leave this app's state only.

from django.db import migrations


class Migration(migrations.Migration):

    dependencies = [
        ('worker', '0007_tracking_chunks'),
        ('jobs', '0001_initial'),
        ('video_ingest', '0003_detections_from_worker'),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(state_operations=[
            migrations.DeleteModel(name='Job'),
            migrations.DeleteModel(name='DetectionsFile'),
            migrations.DeleteModel(name='DetectionsChunk'),
        ]),
    ]
