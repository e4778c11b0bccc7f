"""Reading sweep results: `read_runs(dir)`."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Union


def read_runs(path: Union[str, "os.PathLike[str]"]) -> Any:
    """Every run record of the `runs.jsonl` files at or below `path` (a directory or one
    file), as a pandas DataFrame (one row per run, a `file` column naming its file), or a
    list of dicts when pandas is not installed. A torn last line (a run cut off while being
    written) is skipped, as `ovi sweep` does on resume; any other bad line raises ValueError.
    """
    path = os.fspath(path)
    if os.path.isfile(path):
        files = [path]
    elif os.path.isdir(path):
        files = []
        for root, dirs, names in os.walk(path):
            dirs.sort()
            if "runs.jsonl" in names:
                files.append(os.path.join(root, "runs.jsonl"))
    else:
        raise ValueError(f"{path}: no such file or directory")
    records: List[Dict[str, Any]] = []
    for f in files:
        with open(f, encoding="utf-8") as fh:
            lines = fh.read().split("\n")
        for i, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                if i == len(lines) - 1:  # torn last line (no newline after it)
                    continue
                raise ValueError(f"{f}:{i + 1}: {e}") from None
            rec["file"] = f
            records.append(rec)
    try:
        import pandas as pd
    except ImportError:
        return records
    return pd.DataFrame.from_records(records)
