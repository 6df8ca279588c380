"""Loads a dataset's annotations.json with pycocotools (the COCO API users load them with)
and checks that every annotation's RLE mask has the area the file states and the pixels
of its instance-mask PNG. Exit 0 and 'ok ...' on success; a message and exit 1 otherwise.

usage: python3 tests/coco_check.py DATASET_DIR
"""
import json
import os
import struct
import sys
import zlib

from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
import numpy as np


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
    coco = COCO(os.path.join(root, "annotations.json"))
    n = 0
    robots = 0
    masks = {}
    names = {c["id"]: c["name"] for c in coco.loadCats(coco.getCatIds())}
    if names != {1: "interest", 2: "noise", 3: "robot"}:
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
        if img["mask_file_name"] not in masks:
            masks[img["mask_file_name"]] = read_png16(os.path.join(root, img["mask_file_name"]))
        ids = masks[img["mask_file_name"]]
        if ann["category_id"] == 3:
            # The robot: every part's ID (65280 + part index) in one instance.
            truth = (ids >= 65280) & (ids < 65280 + 10)
            robots += 1
        else:
            truth = ids == 2 + ann["brick"]
        if not np.array_equal(truth, m.astype(bool)):
            print(f"annotation {ann_id}: mask differs from {img['mask_file_name']}")
            return 1
        x, y, w, h = mask_utils.toBbox(rle)
        if [int(x), int(y), int(w), int(h)] != ann["bbox"]:
            print(f"annotation {ann_id}: bbox {ann['bbox']} vs RLE {[x, y, w, h]}")
            return 1
        n += 1
    if n == 0 or robots == 0:
        print(f"{n} annotations, {robots} of the robot")
        return 1
    print(f"ok: {len(coco.getImgIds())} images, {n} annotations ({robots} of the robot), areas, masks and boxes agree")
    return 0


if __name__ == "__main__":
    sys.exit(main())
