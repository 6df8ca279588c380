"""Domain shift between two looks: trains an ultralytics YOLO detector from scratch on each
of two YOLO exports and evaluates each on the test split of both (four APs).

    isolate dataset --scenes 100 --seed 1 --split 0.8,0.1,0.1 --out plain
    isolate dataset --scenes 100 --seed 1 --split 0.8,0.1,0.1 --appearance randomised --out randomised
    isolate dataset export plain --format yolo --out plain-yolo
    isolate dataset export randomised --format yolo --out randomised-yolo
    python examples/domain_shift.py plain-yolo/data.yaml randomised-yolo/data.yaml --epochs 10

Needs `pip install ultralytics` (torch: not in CI). Offline, as examples/train_yolo.py:
models built from their yaml, no pretrained weights. Prints a table of box mAP50-95 and
mAP50 (trained on the row's look, evaluated on the column's test split) and, with --json,
writes it.
"""

import argparse
import json
import time
from pathlib import Path

from ultralytics import YOLO


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="the first export's data.yaml (its name: the folder's)")
    ap.add_argument("b", help="the second export's data.yaml")
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--imgsz", type=int, default=128)
    ap.add_argument("--project", default="runs-shift")
    ap.add_argument("--json", help="also write the table here")
    args = ap.parse_args()
    looks = {Path(p).parent.name: p for p in (args.a, args.b)}
    table, t0 = {}, time.time()
    for trained_on, data in looks.items():
        model = YOLO("yolov8n.yaml")
        model.train(
            data=data,
            imgsz=args.imgsz,
            epochs=args.epochs,
            pretrained=False,
            amp=False,
            plots=False,
            device="cpu",
            workers=0,
            project=args.project,
            name=trained_on,
            exist_ok=True,
            verbose=False,
        )
        for tested_on, other in looks.items():
            m = model.val(data=other, split="test", imgsz=args.imgsz, device="cpu", plots=False, verbose=False)
            table[(trained_on, tested_on)] = (float(m.box.map), float(m.box.map50))
    wall = time.time() - t0
    names = list(looks)
    print(f"\nbox mAP50-95 / mAP50, {args.epochs} epochs from scratch, {wall / 60:.0f} min")
    print("trained on \\ tested on | " + " | ".join(names))
    for r in names:
        print(f"{r} | " + " | ".join(f"{table[(r, c)][0]:.3f} / {table[(r, c)][1]:.3f}" for c in names))
    if args.json:
        with open(args.json, "w") as f:
            rows = [{"trained_on": r, "tested_on": c, "map50_95": v[0], "map50": v[1]} for (r, c), v in table.items()]
            json.dump({"epochs": args.epochs, "wall_s": wall, "results": rows}, f, indent=1)


if __name__ == "__main__":
    main()
