"""Reads a WebDataset export (`isolate dataset export`) with the webdataset package and
checks every record against the dataset it came from: the colour, ID and depth bytes equal
the sample's files, the JSON equals the COCO image record with its annotations, every image
of the COCO files is exported once, and the shards hold the records index.json says.
Exit 0 and 'ok ...' on success; a message and exit 1 otherwise.

usage: python3 tests/wds_check.py DATASET_DIR EXPORT_DIR
"""
import json
import os
import sys

import webdataset as wds


def coco_files(root):
    if os.path.exists(os.path.join(root, "annotations.json")):
        return {"all": os.path.join(root, "annotations.json")}
    return {s: os.path.join(root, "annotations", f"{s}.json") for s in ("train", "val", "test")}


def main():
    root, export = sys.argv[1], sys.argv[2]
    index = json.load(open(os.path.join(export, "index.json")))
    if index["format"] != "isolate-webdataset/1":
        print(f"index format {index['format']}")
        return 1
    total = 0
    for split, path in coco_files(root).items():
        coco = json.load(open(path))
        anns = {}
        for a in coco["annotations"]:
            anns.setdefault(a["image_id"], []).append(a)
        images = {img["id"]: img for img in coco["images"]}
        shards = index["shards"].get(split, [])
        urls = [os.path.join(export, s["file"]) for s in shards]
        seen = set()
        if urls:
            for rec in wds.WebDataset(urls, shardshuffle=False):
                meta = json.loads(rec["json"])
                img = images.get(meta["id"])
                if img is None:
                    print(f"{rec['__key__']}: image {meta['id']} is not in {path}")
                    return 1
                expected = dict(img, annotations=anns.get(img["id"], []))
                if meta != expected:
                    print(f"{rec['__key__']}: JSON differs from {path}")
                    return 1
                for ext, field in (("png", "file_name"), ("ids.png", "ids_file_name"), ("depth.png", "depth_file_name")):
                    with open(os.path.join(root, img[field]), "rb") as f:
                        if f.read() != rec[ext]:
                            print(f"{rec['__key__']}.{ext} differs from {img[field]}")
                            return 1
                key = f"{img['sample']:06}-{img['state']}-{img['camera']}"
                if rec["__key__"] != key or key in seen:
                    print(f"record key {rec['__key__']}, expected {key} once")
                    return 1
                seen.add(key)
        if len(seen) != len(images):
            print(f"{split}: {len(seen)} records for {len(images)} images")
            return 1
        if sum(s["records"] for s in shards) != len(seen):
            print(f"{split}: index.json says {sum(s['records'] for s in shards)} records")
            return 1
        total += len(seen)
    if total != index["records"] or total == 0:
        print(f"{total} records, index.json says {index['records']}")
        return 1
    print(f"ok: {total} records in {sum(len(v) for v in index['shards'].values())} shards match the dataset")
    return 0


if __name__ == "__main__":
    sys.exit(main())
