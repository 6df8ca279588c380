"""A screenshot of the rerun viewer on one recording of an isolate run, as the README shows.

    python scripts/rerun_screenshot.py RUN.rrd RECORDING_ID UNTIL_S OUT.png

The recording RECORDING_ID (`scene/planner`) of RUN.rrd is cut at UNTIL_S seconds of
simulated time (the viewer, following the end of what it holds, then shows that instant:
the arm mid-push), given a layout (the world in 3D, the top camera with the perception's
regions, the planner's log) and opened in the viewer with no window (`rerun --headless
--screenshot-to`), which writes OUT.png. Needs rerun-sdk (`pip install rerun-sdk==0.36.*`)
and a Vulkan adapter (lavapipe will do).
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import pyarrow.compute as pc
import rerun as rr
import rerun.blueprint as rrb
from rerun.experimental import Chunk, ChunkStore, RrdReader


def cut(path, recording_id, until_s, out):
    reader = RrdReader(path)
    store = next(s for s in reader.recordings() if s.recording_id == recording_id)
    until_ns = int(until_s * 1e9)
    chunks = []
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        if "sim_time_s" in batch.schema.names:
            keep = pc.less_equal(batch.column("sim_time_s").cast("int64"), until_ns)
            batch = batch.filter(keep)
            if batch.num_rows == 0:
                continue
        chunks.extend(Chunk.from_record_batch(batch))
    ChunkStore.from_chunks(chunks).write_rrd(
        out, application_id=store.application_id, recording_id=store.recording_id
    )


def main():
    run, recording_id, until_s, png = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
    with tempfile.TemporaryDirectory() as tmp:
        cut_rrd = Path(tmp) / "cut.rrd"
        cut(run, recording_id, until_s, cut_rrd)
        layout = Path(tmp) / "layout.rbl"
        # The viewer's start-up notices cover its right edge for a while: the planner's log
        # goes there, and the picture is cropped before it.
        rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Spatial2DView(
                        name="top camera: instance IDs and the perception's regions",
                        origin="/world/cameras/top",
                        contents=["+ /world/cameras/top/ids", "+ /world/cameras/top/regions"],
                    ),
                    rrb.Spatial2DView(
                        name="eval-1: colour", origin="/world/cameras/eval-1",
                        contents=["+ /world/cameras/eval-1/colour"],
                    ),
                ),
                rrb.Spatial3DView(
                    name="world: the arm sweeping, the planned push",
                    origin="/world",
                    contents=["+ /world/**", "- /world/cameras/**"],
                    eye_controls=rrb.EyeControls3D(position=[0.75, 0.55, 0.6], look_target=[0.0, -0.12, 0.0]),
                    defaults=[
                        rr.Boxes3D.from_fields(show_labels=False),
                        rr.Cylinders3D.from_fields(show_labels=False),
                        rr.Points3D.from_fields(show_labels=False),
                    ],
                ),
                rrb.TextLogView(name="planner", origin="/log"),
                column_shares=[2, 4, 2],
            ),
            rrb.TimePanel(timeline="sim_time_s", play_state="following"),
            collapse_panels=True,
        ).save("isolate", layout)
        subprocess.run(
            [
                "rerun",
                "--headless",
                "--window-size",
                "1600x800",
                "--screenshot-to",
                png,
                str(cut_rrd),
                str(layout),
            ],
            check=True,
        )
    # Crop the notices off (keep the left three quarters), at half the viewer's pixels.
    from PIL import Image

    image = Image.open(png)
    image = image.crop((0, 0, int(image.width * 0.78), image.height))
    image.resize((image.width // 2, image.height // 2), Image.LANCZOS).save(png, optimize=True)


if __name__ == "__main__":
    main()
