"""Loads a dataset's annotations.json with pycocotools (the COCO API users load them with)
and checks that every annotation's RLE mask has the area the file states and the pixels
of its instance-ID PNG, that ids start at 1, and that colour images are RGB; then scores the
ground truth against itself with COCOeval, which must give AP 1.0 for bbox and segm.
Exit 0 and 'ok ...' on success; a message and exit 1 otherwise.

usage: python3 tests/coco_check.py DATASET_DIR [ANNOTATIONS_FILE]
"""
import json
import os
import struct
import sys
import zlib

from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval
import numpy as np


def png_header(path):
    """(width, height, bit depth, colour type) of a PNG."""
    with open(path, "rb") as f:
        data = f.read(33)
    return struct.unpack(">IIBB", data[16:26])


def self_ap(coco, iou_type):
    """COCOeval AP of the ground truth scored as detections of itself."""
    dets = []
    for ann in coco.dataset["annotations"]:
        img = coco.imgs[ann["image_id"]]
        seg = ann["segmentation"]
        if isinstance(seg["counts"], list):
            seg = mask_utils.frPyObjects(seg, img["height"], img["width"])
        det = {"image_id": ann["image_id"], "category_id": ann["category_id"], "score": 1.0}
        if iou_type == "bbox":
            det["bbox"] = ann["bbox"]
        else:
            counts = seg["counts"]
            det["segmentation"] = {"size": seg["size"], "counts": counts.decode() if isinstance(counts, bytes) else counts}
        dets.append(det)
    import contextlib, io
    with contextlib.redirect_stdout(io.StringIO()):
        e = COCOeval(coco, coco.loadRes(dets), iou_type)
        e.evaluate()
        e.accumulate()
        e.summarize()
    return e.stats[0]


def read_png16(path):
    """Decodes a 16-bit greyscale PNG (what the dataset writes) without extra packages."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 16 and colour == 0, f"{path}: not 16-bit grey"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * 2
    out = np.zeros((height, width), dtype=np.int64)
    prev = bytearray(stride)
    i = 0
    for y in range(height):
        ftype = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - 2] if x >= 2 else 0
            b = prev[x]
            c = prev[x - 2] if x >= 2 else 0
            if ftype == 1:
                line[x] = (line[x] + a) & 255
            elif ftype == 2:
                line[x] = (line[x] + b) & 255
            elif ftype == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pr) & 255
        out[y] = np.frombuffer(bytes(line), dtype=">u2")
        prev = line
    return out


def main():
    root = sys.argv[1]
    name = sys.argv[2] if len(sys.argv) > 2 else "annotations.json"
    import contextlib, io
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(os.path.join(root, name))
    if not coco.getImgIds():
        print(f"ok: {name} is empty")
        return 0
    if min(coco.getImgIds()) < 1 or min(coco.getAnnIds()) < 1:
        print("ids must start at 1")
        return 1
    n = 0
    robots = 0
    amodal_n = 0
    hidden_n = 0
    masks = {}
    names = {c["id"]: c["name"] for c in coco.loadCats(coco.getCatIds())}
    if names != {1: "interest", 2: "noise", 3: "robot", 4: "distractor"}:
        print(f"categories {names}")
        return 1
    for ann_id in sorted(coco.getAnnIds()):
        ann = coco.loadAnns(ann_id)[0]
        img = coco.loadImgs(ann["image_id"])[0]
        rle = coco.annToRLE(ann)
        area = int(mask_utils.area(rle))
        if area != ann["area"]:
            print(f"annotation {ann_id}: RLE area {area} != stated area {ann['area']}")
            return 1
        m = coco.annToMask(ann)
        if m.shape != (img["height"], img["width"]):
            print(f"annotation {ann_id}: mask shape {m.shape}")
            return 1
        if img["ids_file_name"] not in masks:
            masks[img["ids_file_name"]] = read_png16(os.path.join(root, img["ids_file_name"]))
            w, h, depth, colour = png_header(os.path.join(root, img["file_name"]))
            if (depth, colour) != (8, 2):
                print(f"{img['file_name']}: not 8-bit RGB (depth {depth}, colour type {colour})")
                return 1
        ids = masks[img["ids_file_name"]]
        if ann["category_id"] == 3:
            # The robot: every part's ID (65280 + part index) in one instance.
            truth = (ids >= 65280) & (ids < 65280 + 10)
            robots += 1
        else:
            truth = ids == 2 + ann["brick"]
        if not np.array_equal(truth, m.astype(bool)):
            print(f"annotation {ann_id}: mask differs from {img['ids_file_name']}")
            return 1
        x, y, w, h = mask_utils.toBbox(rle)
        if [int(x), int(y), int(w), int(h)] != ann["bbox"]:
            print(f"annotation {ann_id}: bbox {ann['bbox']} vs RLE {[x, y, w, h]}")
            return 1
        vf = ann["visible_fraction"]
        if not 0 < vf <= 1:
            print(f"annotation {ann_id}: visible_fraction {vf}")
            return 1
        if "amodal_segmentation" in ann:
            seg = ann["amodal_segmentation"]
            if isinstance(seg["counts"], list):
                seg = mask_utils.frPyObjects(seg, img["height"], img["width"])
            full = mask_utils.decode(seg).astype(bool)
            if int(full.sum()) != ann["amodal_area"]:
                print(f"annotation {ann_id}: amodal area {ann['amodal_area']} vs mask {full.sum()}")
                return 1
            if (truth & ~full).any():
                print(f"annotation {ann_id}: visible pixels outside the amodal mask")
                return 1
            if abs(vf - truth.sum() / full.sum()) > 1e-6:
                print(f"annotation {ann_id}: visible_fraction {vf} vs {truth.sum() / full.sum()}")
                return 1
            # Unoccluded (every pixel of the amodal mask shows the instance itself): 1.
            if bool((truth == full).all()) != (vf == 1.0):
                print(f"annotation {ann_id}: visible_fraction {vf} but occluded pixels {(full & ~truth).sum()}")
                return 1
            amodal_n += 1
        n += 1
    if n == 0 or robots == 0:
        print(f"{n} annotations, {robots} of the robot")
        return 1
    for img in coco.dataset["images"]:
        for h in img["hidden"]:
            if h["visible_fraction"] != 0 or "segmentation" in h:
                print(f"image {img['id']}: hidden entry {h}")
                return 1
            ids = read_png16(os.path.join(root, img["ids_file_name"]))
            own = (ids >= 65280) if h["category_id"] == 3 else (ids == 2 + h["brick"])
            if own.any():
                print(f"image {img['id']}: hidden brick {h.get('brick')} is visible")
                return 1
            hidden_n += 1
    aps = {t: self_ap(coco, t) for t in ("bbox", "segm")}
    if any(ap != 1.0 for ap in aps.values()):
        print(f"COCOeval of the ground truth against itself: AP {aps}, not 1.0")
        return 1
    print(f"ok: {len(coco.getImgIds())} images, {n} annotations ({robots} of the robot, {amodal_n} with amodal masks, {hidden_n} hidden), areas, masks and boxes agree, COCOeval AP bbox {aps['bbox']} segm {aps['segm']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
