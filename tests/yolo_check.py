"""Loads a YOLO export with ultralytics' own dataset checker and dataset class.

Usage: yolo_check.py DATA_YAML detect|segment

Checks that `check_det_dataset` accepts data.yaml (splits found, classes named) and that
`YOLODataset` builds every split, finding every image's labels with no corrupt image or
label; prints "ok: ..." with the counts. Exit 1 on any failure.
"""

import sys
from pathlib import Path

from ultralytics.data.dataset import YOLODataset
from ultralytics.data.utils import check_det_dataset


def main():
    yaml, task = sys.argv[1], sys.argv[2]
    data = check_det_dataset(yaml)
    assert data["nc"] == 4 and list(data["names"].values()) == [
        "interest",
        "noise",
        "robot",
        "distractor",
    ], data["names"]
    counts = []
    for split in ("train", "val", "test"):
        if not data.get(split):
            continue
        ds = YOLODataset(img_path=data[split], data=data, task=task, imgsz=64, augment=False)
        images = len(list(Path(data[split]).glob("*.png")))
        assert len(ds) == images, (split, len(ds), images)
        instances = sum(len(lb["cls"]) for lb in ds.labels)
        lines = sum(
            len(Path(f).read_text().splitlines())
            for f in ds.label_files
        )
        assert instances == lines, (split, instances, lines)
        if task == "segment":
            assert all(len(lb["segments"]) == len(lb["cls"]) for lb in ds.labels), split
        item = ds[0]
        assert item["img"].shape[0] == 3, item["img"].shape
        counts.append(f"{split}: {len(ds)} images, {instances} instances")
    print("ok:", task, "; ".join(counts))


if __name__ == "__main__":
    main()
