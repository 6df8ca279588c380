"""Datasets made by ``isolate dataset``, read as numpy arrays with their annotations."""

import json
import os

import numpy as np

from ._isolate import read_png


class Dataset:
    """The images of one COCO file of a dataset folder, each as a dict:

    ``colour`` ``uint8 [H, W, 3]``, ``ids`` ``uint16 [H, W]`` (instance IDs), ``depth_m``
    ``float32 [H, W]`` (metres; 0 where nothing was drawn), ``image`` (the COCO image entry:
    file name, size, ``k``, ``world_from_camera``, ...), ``annotations`` (its COCO
    annotations). Images are read when indexed.
    """

    def __init__(self, root, split=None):
        self.root = os.fspath(root)
        if split is None:
            path = os.path.join(self.root, "annotations.json")
            if not os.path.exists(path):
                splits = os.path.join(self.root, "annotations")
                if os.path.isdir(splits):
                    raise FileNotFoundError(
                        f"{self.root} is split ({', '.join(sorted(os.listdir(splits)))}): give split='train', 'val' or 'test'"
                    )
        else:
            path = os.path.join(self.root, "annotations", f"{split}.json")
        if not os.path.exists(path):
            raise FileNotFoundError(f"{path}: no such COCO file (is {self.root} a dataset made by `isolate dataset`?)")
        with open(path, encoding="utf-8") as f:
            self.coco = json.load(f)
        self.images = self.coco["images"]
        self.categories = {c["id"]: c["name"] for c in self.coco["categories"]}
        by_image = {}
        for a in self.coco["annotations"]:
            by_image.setdefault(a["image_id"], []).append(a)
        self._annotations = by_image

    def __len__(self):
        return len(self.images)

    def __getitem__(self, i):
        image = self.images[i]
        colour = read_png(os.path.join(self.root, image["file_name"]))
        ids = read_png(os.path.join(self.root, image["ids_file_name"]))
        depth_mm = read_png(os.path.join(self.root, image["depth_file_name"]))
        return {
            "colour": colour,
            "ids": ids,
            "depth_m": depth_mm.astype(np.float32) / 1000.0,
            "image": image,
            "annotations": self._annotations.get(image["id"], []),
        }

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]


def load_dataset(root, split=None):
    """The dataset in folder ``root`` (``split``: ``"train"``, ``"val"`` or ``"test"`` for a
    split dataset)."""
    return Dataset(root, split)
