"""Reads an isolate recording (.rrd) back with the rerun-sdk package and prints what it holds
as one JSON line, for tests/record.rs to check.

    python rrd_check.py FILE.rrd [--ids RECORDING ENTITY PUSH OUT.raw]

Per recording (in file order): its id and application id, its entity paths, the static
ones, per entity the number of temporal rows and the sim_time_s range (nanoseconds) at
each value of the `push` timeline, and a digest of its content apart from row ids and
wall-clock times (equal for equal recordings, whatever the chunk boundaries). With --ids,
the segmentation image of ENTITY logged last at PUSH in RECORDING is written to OUT.raw
(16-bit little-endian, row-major) and its size printed.
"""

import hashlib
import json
import sys

from rerun.experimental import RrdReader

# Row ids and wall-clock times differ between two recordings of the same episode.
SKIPPED = {"rerun.controls.RowId", "log_time", "RecordingInfo:start_time"}


def as_plain(column, i):
    value = column[i]
    kind = str(column.type)
    if "timestamp" in kind or "duration" in kind:
        return value.cast("int64").as_py() if hasattr(value, "cast") else value.value
    return value.as_py()


def main():
    path = sys.argv[1]
    ids_request = None
    if "--ids" in sys.argv:
        k = sys.argv.index("--ids")
        ids_request = sys.argv[k + 1 : k + 5]
    reader = RrdReader(path)
    out = {"recordings": []}
    for store in reader.recordings():
        entities = set()
        statics = set()
        rows = {}
        lines = []
        found_ids = None
        for chunk in reader.stream(store=store):
            entity = chunk.entity_path
            entities.add(entity)
            batch = chunk.to_record_batch()
            names = [n for n in batch.schema.names if n not in SKIPPED]
            if chunk.is_static:
                statics.add(entity)
            push = batch.column("push") if "push" in batch.schema.names else None
            sim = batch.column("sim_time_s") if "sim_time_s" in batch.schema.names else None
            for i in range(batch.num_rows):
                cells = {n: as_plain(batch.column(n), i) for n in names}
                lines.append(json.dumps([entity, chunk.is_static, cells], sort_keys=True))
                if push is None or push[i].as_py() is None:
                    continue
                p = str(push[i].as_py())
                t = sim[i].cast("int64").as_py() if sim is not None else None
                e = rows.setdefault(entity, {}).setdefault(p, {"rows": 0, "min_ns": t, "max_ns": t})
                e["rows"] += 1
                if t is not None:
                    e["min_ns"] = min(e["min_ns"], t)
                    e["max_ns"] = max(e["max_ns"], t)
                if (
                    ids_request
                    and store.recording_id == ids_request[0]
                    and entity == ids_request[1]
                    and p == ids_request[2]
                    and "SegmentationImage:buffer" in names
                ):
                    found_ids = (cells["SegmentationImage:buffer"][0], cells["SegmentationImage:format"][0])
        lines.sort()
        digest = hashlib.sha256("\n".join(lines).encode()).hexdigest()
        record = {
            "id": store.recording_id,
            "application_id": store.application_id,
            "entities": sorted(entities),
            "static": sorted(statics),
            "rows": rows,
            "digest": digest,
        }
        if found_ids is not None:
            buffer, image_format = found_ids
            with open(ids_request[3], "wb") as f:
                f.write(bytes(buffer))
            record["ids"] = {
                "width": image_format["width"],
                "height": image_format["height"],
                "channel_datatype": image_format["channel_datatype"],
            }
        out["recordings"].append(record)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
