"""Frozen dataclasses to and from TOML, strictly: unknown keys and wrong types are refused."""

from __future__ import annotations

import dataclasses
import enum
import os
import re
import tempfile
import tomllib
import typing
from pathlib import Path

import tomli_w

from twin.errors import ParameterError


def dataclass_to_dict(obj) -> dict:
    """Nested plain dict of a (nested) dataclass; enums as their values, tuples as lists; fields marked
    ``metadata={"toml": False}`` left out."""
    out = {}
    for f in dataclasses.fields(obj):
        if f.metadata.get("toml", True) is False:  # a field that lives in Python only
            continue
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out[f.name] = dataclass_to_dict(value)
        elif isinstance(value, enum.Enum):
            out[f.name] = value.value
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


def _convert(name: str, hint, value, default=None):
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ParameterError(name, value, "a table")
        return dataclass_from_dict(hint, value, prefix=name, base=default)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(name, value, "a number")
        try:
            return float(value)
        except OverflowError:  # a TOML integer beyond the float range
            raise ParameterError(name, value, "a finite real number") from None
    if hint is int or hint is bool or hint is str:
        if type(value) is not hint:
            raise ParameterError(name, value, f"a value of type {hint.__name__}")
        return value
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except ValueError:
            raise ParameterError(name, value, "one of " + ", ".join(str(m.value) for m in hint)) from None
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ParameterError(name, value, "a list")
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            args = (args[0],) * len(value)
        if len(args) != len(value):
            raise ParameterError(name, value, f"a list of {len(args)} values")
        return tuple(_convert(f"{name}[{i}]", a, v) for i, (a, v) in enumerate(zip(args, value)))
    return value


def _default(f: dataclasses.Field):
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None if f.default is dataclasses.MISSING else f.default


def dataclass_from_dict(cls, data: dict, prefix: str = "", base=None):
    """Build ``cls`` from ``data``; keys missing from ``data`` take the field defaults.

    With ``base`` (an instance of ``cls``) the missing keys take ``base``'s
    values instead: a partial ``[plant.lugre_load]`` table keeps the load's own
    defaults, not those of a bare ``LuGre()``.

    A key that ``cls.RENAMED_KEYS`` maps to its new name (a setting renamed
    since the file was written) is read as that name: old files keep loading.
    """
    hints = typing.get_type_hints(cls)
    by_name = {f.name: f for f in dataclasses.fields(cls) if f.init and f.metadata.get("toml", True) is not False}
    renamed = getattr(cls, "RENAMED_KEYS", {})
    kwargs = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else key
        if key in renamed:
            if renamed[key] in data:
                raise ParameterError(path, value, f"only one of {key} and {renamed[key]} (its new name)")
            key = renamed[key]
        if key not in by_name:
            raise ParameterError(path, value, "one of the keys " + ", ".join(sorted(by_name)))
        default = None
        if dataclasses.is_dataclass(hints[key]):
            default = getattr(base, key) if base is not None else _default(by_name[key])
        kwargs[key] = _convert(path, hints[key], value, default)
    try:
        return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)
    except ParameterError as err:  # a section that names its own fields in full is not prefixed again
        raise err.within(prefix) from None  # one prefix: a section naming its own fields is not prefixed again
    except ValueError as err:  # another package's error of the same shape (controllers.errors.SpecError)
        if not all(hasattr(err, a) for a in ("name", "value", "expected")):
            raise
        raise ParameterError(err.name, err.value, err.expected).within(prefix) from None


def read_toml(path: str | Path, *, name: str) -> dict:
    """Parse a TOML file; a missing or malformed file raises :class:`ParameterError`."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8-sig"))  # a byte-order mark is skipped
    except FileNotFoundError:
        raise ParameterError(name, str(path), "an existing TOML file") from None
    except OSError as err:  # a folder, no permission, ...
        raise ParameterError(name, str(path), f"a readable TOML file ({err.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ParameterError(name, str(path), f"valid TOML ({err})") from None


def write_toml_atomic(data: dict, path: str | Path) -> None:
    """Write ``data`` as TOML to ``path`` through a temporary file and a rename."""
    write_bytes_atomic(tomli_w.dumps(data).encode(), path)


FILE_MODE = 0o644  # run-folder files are readable by others, as a plain open() would leave them


def check_writable_folder(folder: str | Path, *, name: str, value) -> None:
    """Refuse a folder no file can be written in (read-only mount, no permission), before any work.

    The check every write makes before its work starts (run folders, videos, the bench's JSON): a
    hidden temporary file is created there and removed, so the answer is the file system's own.

    Raises
    ------
    ParameterError
        ``name`` = ``value``: "a writable folder (<why>)", e.g. ``Read-only file system``.
    """
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=temp_prefix("write-check"), suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        raise ParameterError(name, str(value), f"a writable folder ({err.strerror or err})") from None


def temp_prefix(name: str) -> str:
    """``.<name>.<pid>-``: the start of a hidden temporary sibling of ``name`` owned by this process."""
    return f".{name}.{os.getpid()}-"


def _owner_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def stale_siblings(path: str | Path, suffix: str) -> list[Path]:
    """Hidden siblings ``.<name>.<pid>-<random><suffix>`` of ``path`` left by a process that has ended.

    These are the temporaries of :func:`temp_path_beside`, :func:`write_bytes_atomic`
    and :func:`twin.runs.folder.atomic_run_folder` for the same target, left
    behind by a run killed with SIGKILL (or a crash of the interpreter). A
    sibling whose process still runs is not listed; one of the earlier form
    ``.<name>.<random><suffix>`` (no process id) is.
    """
    path = Path(path)
    head = f".{path.name}."
    out = []
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return []
    for p in entries:
        n = p.name
        if not (n.startswith(head) and n.endswith(suffix)):
            continue
        middle = n[len(head):len(n) - len(suffix)]
        owned = re.fullmatch(r"(\d+)-[a-z0-9_]+", middle)
        if owned is not None:
            if not _owner_alive(int(owned.group(1))):
                out.append(p)
        elif re.fullmatch(r"[a-z0-9_]{8}", middle):  # the earlier form, before the process id
            out.append(p)
    return sorted(out)


def remove_stale_temporaries(path: str | Path) -> None:
    """Delete the stale ``.tmp`` files (:func:`stale_siblings`) of the file ``path``."""
    for p in stale_siblings(path, ".tmp"):
        if p.is_file() and not p.is_symlink():
            p.unlink(missing_ok=True)


def temp_path_beside(path: str | Path) -> Path:
    """A new empty hidden file next to ``path`` (same folder, so a rename onto it is atomic).

    Stale temporaries of the same target (:func:`stale_siblings`) are removed first.
    """
    path = Path(path)
    remove_stale_temporaries(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=temp_prefix(path.name), suffix=".tmp")
    os.fchmod(fd, FILE_MODE)
    os.close(fd)
    return Path(name)


def write_bytes_atomic(payload: bytes, path: str | Path) -> None:
    """Write ``payload`` to ``path`` so that a crash leaves either the old file or the new one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=temp_prefix(path.name), suffix=".tmp")
    os.fchmod(fd, FILE_MODE)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
