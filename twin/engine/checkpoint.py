"""Resume an interrupted validation: finished results persisted, one JSON line each.

The checkpoint of a validation run into ``<parent>/<name>`` is the hidden file
``<parent>/.<name>.validate-<fingerprint>.resume`` beside the run folder (not
inside it: the run folder is built in a temporary folder that an interrupted
run removes). Its first line holds the fingerprint; every further line is
``{"key": ..., "result": ...}`` for one finished task result (a consistency
pair, a budget configuration, a Monte Carlo sample), appended, flushed and
synced as soon as it is known. A run killed at any moment leaves at most one
incomplete last line, which is ignored. A line that is JSON but not a usable
record (the caller's ``check``) is dropped, listed in :attr:`Checkpoint.dropped`,
and its result computed again.

The fingerprint is a hash of everything a result depends on: the scenario
(every parameter, the seed included; not the number of samples nor the chunk
size, which do not change any one sample's result) and the designed
controllers; its first 16 hex digits are in the file name, so another
scenario into the same folder has its own checkpoint (a file whose header
does not match is ignored and started anew). A run that completes removes
its checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import replace
from pathlib import Path

from twin.scenario import Scenario, scenario_to_dict

FORMAT = "belt-twin validate checkpoint 1"


def fingerprint(scenario: Scenario, controllers_payload: bytes) -> str:
    """Hex SHA-256 of the scenario (sample count and chunk size left out) and the controllers."""
    mc = replace(scenario.validation.monte_carlo, samples=0, chunk_size=1)
    key = replace(scenario, validation=replace(scenario.validation, monte_carlo=mc))
    h = hashlib.sha256()
    h.update(FORMAT.encode())
    h.update(json.dumps(scenario_to_dict(key), sort_keys=True).encode())
    h.update(controllers_payload)
    return h.hexdigest()


class Checkpoint:
    """The results finished so far, on disk (module docstring).

    Parameters
    ----------
    path
        The checkpoint file.
    fingerprint
        What the stored results must have been computed for.
    """

    def __init__(self, path: str | Path, fingerprint: str):
        self.path = Path(path)
        self.fingerprint = fingerprint
        self.dropped: list[tuple[str, str]] = []  # (key, why) of the records load() refused
        self.appended = 0  # results appended by this run
        self.loaded = 0  # results load() kept

    @classmethod
    def beside(cls, run_folder: str | Path, fingerprint: str) -> "Checkpoint":
        """The checkpoint of the run folder ``run_folder`` (its parent must exist)."""
        folder = Path(os.path.abspath(os.fspath(run_folder)))
        return cls(folder.parent / f".{folder.name}.validate-{fingerprint[:16]}.resume", fingerprint)

    def load(self, check=None) -> dict[str, object]:
        """The stored results by key; ``{}`` for a missing file or another fingerprint.

        ``check(key, result)`` returns why a record cannot be used (``None``: it
        can); such records are left out and listed in :attr:`dropped`.
        """
        self.dropped = []
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError):
            return {}
        if not lines:
            return {}
        try:
            header = json.loads(lines[0])
        except ValueError:
            return {}
        if header != {"format": FORMAT, "fingerprint": self.fingerprint}:
            return {}
        out = {}
        for line in lines[1:]:
            try:
                record = json.loads(line)
            except ValueError:  # the incomplete line of a killed run
                continue
            if not (isinstance(record, dict) and isinstance(record.get("key"), str) and "result" in record):
                self.dropped.append((str(record)[:60], "not a {key, result} record"))
                continue
            problem = None if check is None else check(record["key"], record["result"])
            if problem is None:
                out[record["key"]] = record["result"]
            else:
                out.pop(record["key"], None)
                self.dropped.append((record["key"], problem))
        self.loaded = len(out)
        return out

    def start(self, stored: dict[str, object]) -> None:
        """Begin the file anew holding ``stored`` (what :meth:`load` kept), then append to it."""
        lines = [json.dumps({"format": FORMAT, "fingerprint": self.fingerprint})]
        lines += [json.dumps({"key": k, "result": v}, allow_nan=False) for k, v in stored.items()]
        tmp = self.path.with_name(self.path.name + ".new")
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
        os.replace(tmp, self.path)

    def append(self, key: str, result: object) -> None:
        """Persist one finished result (flushed and synced before returning)."""
        line = json.dumps({"key": key, "result": result}, allow_nan=False) + "\n"
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        self.appended += 1

    def remove(self) -> None:
        """Delete the checkpoint (the run it served is complete)."""
        self.path.unlink(missing_ok=True)
