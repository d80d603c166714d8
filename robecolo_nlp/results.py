"""Writing results: JSON and NPZ files appear complete or not at all."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def _default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _atomic(path, write):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_json(path, data):
    """Write JSON atomically (temporary file + rename)."""
    text = json.dumps(data, indent=2, default=_default, allow_nan=False)
    return _atomic(path, lambda fh: fh.write((text + "\n").encode()))


def write_text(path, text):
    return _atomic(path, lambda fh: fh.write(text.encode()))


def write_npz(path, **arrays):
    return _atomic(path, lambda fh: np.savez_compressed(fh, **arrays))


def save_figure(fig, path, dpi=130):
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    return _atomic(path, lambda fh: fh.write(buf.getvalue()))


def read_json(path):
    with open(path) as fh:
        return json.load(fh)
