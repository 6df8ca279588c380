"""Trains an ultralytics YOLO detector (or segmenter) from scratch on an isolate dataset.

    isolate dataset --scenes 200 --seed 0 --split 0.8,0.1,0.1 --out ds
    isolate dataset export ds --format yolo --out ds-yolo        # or --format yolo-seg
    python examples/train_yolo.py ds-yolo/data.yaml --epochs 30

Needs `pip install ultralytics` (it pulls torch: gigabytes, which is why CI leaves it out).
Runs offline: the model is built from its yaml with no pretrained weights, and the steps
that download (the AMP check's weights, the plots' font) are off. Prints the validation
box mAP (and mask mAP for a segmentation export) at the end.
"""

import argparse

from ultralytics import YOLO


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="the export's data.yaml")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--imgsz", type=int, default=128, help="the dataset's image size")
    ap.add_argument("--segment", action="store_true", help="a yolo-seg export")
    ap.add_argument("--project", default="runs", help="where ultralytics writes its run")
    args = ap.parse_args()
    model = YOLO("yolov8n-seg.yaml" if args.segment else "yolov8n.yaml")
    results = model.train(
        data=args.data,
        imgsz=args.imgsz,
        epochs=args.epochs,
        pretrained=False,
        amp=False,
        plots=False,
        device="cpu",
        workers=0,
        project=args.project,
        name="isolate",
        exist_ok=True,
    )
    for key, value in sorted(results.results_dict.items()):
        print(f"{key}: {value:.4f}")


if __name__ == "__main__":
    main()
