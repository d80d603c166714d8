"""Resumable stages in one results folder: input hashes, a manifest, stale files removed.

A stage is a name, a dict of *inputs* (anything JSON-able: the spec's content
hash, a solver file's content hash, options, the digests of upstream stages),
a ``compute`` function that writes files into the folder, and a ``load``
function that reads back what later stages need.  The files a stage wrote
are found by comparing the folder before and after it (every write is an
atomic replace, so a rewritten file is a new inode), which keeps stages free
of bookkeeping: a stage that starts writing more files is covered as it is.

``manifest.json`` is rewritten atomically after each stage: per stage its
input hash, status (``done`` / ``incomplete``) and files with their SHA-256.

``StageRunner(folder, resume)``:

* without ``resume``: every file listed in an old manifest is removed first
  (and the manifest itself), so no stage of an earlier run survives;
* with ``resume``: a stage is reused if the old manifest has it ``done`` with
  the same input hash and all its files exist with the recorded SHA-256; the
  first stage that is not reused is recomputed, and so is every later stage —
  the files the old manifest lists for them are removed before it runs.

Files the manifest never listed are never touched.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from pathlib import Path

from ..files import write_json
from ..progress import info

MANIFEST = "manifest.json"
FORMAT = 1


def digest(obj) -> str:
    """SHA-256 of a JSON-able object (sorted keys), hex."""
    text = json.dumps(obj, sort_keys=True, default=_plain, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(obj):
    if dataclasses.is_dataclass(obj):
        return repr(obj)
    if isinstance(obj, Path):
        return str(obj)
    return repr(obj)


def content_hash(obj, drop=("source",)) -> str:
    """Hash of a frozen dataclass (a Spec, a SolverConfig) by content, not by file name."""
    if dataclasses.is_dataclass(obj):
        obj = dataclasses.replace(obj, **{f: "" for f in drop
                                          if f in {x.name for x in dataclasses.fields(obj)}})
    return hashlib.sha256(repr(obj).encode()).hexdigest()


def file_hash(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _snapshot(folder: Path, skip):
    out = {}
    for root, dirs, files in os.walk(folder):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        for name in files:
            if name.startswith("."):       # temporary files of atomic writes
                continue
            p = Path(root) / name
            rel = p.relative_to(folder).as_posix()
            if rel in skip:
                continue
            try:
                st = p.stat()
            except OSError:
                continue
            out[rel] = (st.st_ino, st.st_mtime_ns, st.st_size)
    return out


def _inside(folder: Path, rel):
    p = (folder / rel)
    try:
        p.resolve().relative_to(folder.resolve())
    except (ValueError, OSError):
        return None
    return p


class StageRunner:
    def __init__(self, folder, resume=False, log=info, protected=()):
        self.folder = Path(folder)
        self.resume = resume
        self.log = log
        self.protected = {MANIFEST, *protected}   # never listed as stage files
        self.old = self._read_old()
        self.stages = {}        # this run: name -> entry (insertion order = run order)
        self.rerun = not resume
        self.summary = {}       # name -> {status, input_hash, wall_s}
        if not resume:
            self._remove(list(self.old))
        elif not self.old:
            self.log(f"    resume: no usable {MANIFEST} in {self.folder}: every stage runs")

    # -- manifest ---------------------------------------------------------

    def _read_old(self):
        path = self.folder / MANIFEST
        if not path.is_file():
            return {}
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            stages = data["stages"]
            if data.get("format") != FORMAT or not isinstance(stages, list):
                raise ValueError("format")
            old = {}
            for s in stages:
                if not (isinstance(s, dict) and isinstance(s.get("name"), str)
                        and isinstance(s.get("files"), dict)):
                    raise ValueError("entry")
                old[s["name"]] = s
            return old
        except (OSError, ValueError, KeyError, TypeError) as exc:
            self.log(f"    {path}: unreadable manifest ({type(exc).__name__}); "
                     f"its files are left alone")
            return {}

    def _write(self):
        write_json(self.folder / MANIFEST, {"format": FORMAT,
                                            "stages": list(self.stages.values())})

    def _remove(self, names):
        """Delete the files the old manifest lists for these stages; forget them."""
        removed = 0
        for name in names:
            entry = self.old.pop(name, None)
            if not entry:
                continue
            for rel in entry.get("files", {}):
                p = _inside(self.folder, rel)
                if p is not None and p.is_file():
                    p.unlink()
                    removed += 1
        if removed:
            self.log(f"    removed {removed} file(s) of earlier stages "
                     f"({', '.join(names)}) listed in {MANIFEST}")
        if not self.old and (self.folder / MANIFEST).exists() and not self.stages:
            (self.folder / MANIFEST).unlink()

    def digest_of(self, name):
        """What later stages hash of stage ``name``: its files and their SHA-256."""
        return digest(self.stages[name]["files"])

    # -- stages -----------------------------------------------------------

    def reusable(self, name, input_hash):
        entry = self.old.get(name)
        if self.rerun or not entry or entry.get("status") != "done" \
                or entry.get("input_hash") != input_hash:
            return False
        for rel, sha in entry["files"].items():
            p = _inside(self.folder, rel)
            if p is None or not p.is_file():
                return False
            try:
                if file_hash(p) != sha:
                    return False
                if rel.endswith(".json"):
                    json.loads(p.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                return False
        return True

    def run(self, name, inputs, compute, load):
        """Run or reuse one stage; returns what ``compute`` / ``load`` return."""
        input_hash = digest({"stage": name, **inputs})
        if self.reusable(name, input_hash):
            entry = dict(self.old.pop(name))
            self.stages[name] = entry
            self._write()
            t0 = time.perf_counter()
            data = load()
            self.summary[name] = {"status": "reused", "input_hash": input_hash,
                                  "wall_s": time.perf_counter() - t0,
                                  "computed_wall_s": entry.get("wall_s")}
            self.log(f"    {name}: reused (inputs unchanged, {input_hash[:12]})")
            return data
        if not self.rerun:
            # the first stage not reused: it and every later stage of the old run go
            self.rerun = True
            self._remove(list(self.old))
        self._remove([name])
        before = _snapshot(self.folder, self.protected)
        t0 = time.perf_counter()
        entry = {"name": name, "input_hash": input_hash, "status": "incomplete", "files": {}}
        self.stages[name] = entry
        try:
            data = compute()
        except BaseException:
            entry["files"] = self._written(before)
            entry["wall_s"] = time.perf_counter() - t0
            self._write()
            raise
        entry["files"] = self._written(before)
        entry["status"] = "done"
        entry["wall_s"] = time.perf_counter() - t0
        self._write()
        self.summary[name] = {"status": "computed", "input_hash": input_hash,
                              "wall_s": entry["wall_s"]}
        return data

    def _written(self, before):
        after = _snapshot(self.folder, self.protected)
        return {rel: file_hash(self.folder / rel) for rel, sig in sorted(after.items())
                if before.get(rel) != sig}
