"""Datasets made by ``isolate dataset``, read as numpy arrays with their annotations."""

import json
import os

import numpy as np

from ._isolate import read_file, read_png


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
        # Read by the engine: a regular file (a FIFO or a device is refused at once).
        try:
            self.coco = json.loads(read_file(path, "coco"))
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: not a COCO file (not JSON: {e})") from None
        if not isinstance(self.coco, dict):
            raise ValueError(f"{path}: not a COCO file (not a JSON object)")
        for key in ("images", "categories", "annotations"):
            if not isinstance(self.coco.get(key), list):
                raise ValueError(f"{path}: not a COCO file (no {key!r} list)")
        self.images = self.coco["images"]
        try:
            self.categories = {c["id"]: c["name"] for c in self.coco["categories"]}
        except (KeyError, TypeError):
            raise ValueError(f"{path}: a category without \"id\" or \"name\"") from None
        by_image = {}
        for k, a in enumerate(self.coco["annotations"]):
            if not isinstance(a, dict) or "image_id" not in a:
                raise ValueError(f"{path}: annotations[{k}] has no \"image_id\"")
            by_image.setdefault(a["image_id"], []).append(a)
        self._annotations = by_image

    def __len__(self):
        return len(self.images)

    def _path(self, image, key):
        """The file an image entry names under ``key``, which must be a relative path inside
        the dataset folder (``ValueError`` for ``../`` or an absolute path)."""
        name = image.get(key)
        if not isinstance(name, str) or not name:
            raise ValueError(f"image {image.get('id')}: no {key}")
        parts = name.replace("\\", "/").split("/")
        if os.path.isabs(name) or ".." in parts:
            raise ValueError(
                f"image {image.get('id')}: {key} {name!r} is not a path inside the dataset folder {self.root}"
            )
        return os.path.join(self.root, *parts)

    def __getitem__(self, i):
        image = self.images[i]
        if not isinstance(image, dict) or "id" not in image:
            raise ValueError(f"{self.root}: images[{i}] has no \"id\"")
        colour = read_png(self._path(image, "file_name"))
        ids = read_png(self._path(image, "ids_file_name"))
        depth_mm = read_png(self._path(image, "depth_file_name"))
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
