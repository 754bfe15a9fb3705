"""How much memory a simulation may use: ``MemAvailable``, a container's cgroup limit.

:func:`available_memory` is what :func:`fxtc.simulation.memory_limit` halves by default:
the smaller of ``MemAvailable`` (``/proc/meminfo``) and the room left under the cgroup
limit of this process (``memory.max - memory.current`` of cgroup v2, for the group and
its parents; ``memory.limit_in_bytes - memory.usage_in_bytes`` of v1).
"""

from __future__ import annotations

import os

from fxtc import _checks

__all__ = ["CGROUP_ROOT", "available_memory", "limit_value"]


#: Root of the cgroup file system (read for a container's memory limit).
CGROUP_ROOT = "/sys/fs/cgroup"


def _read_number(path: str) -> float | None:
    """Return the number in a cgroup file (``None``: no such file, ``max`` or unreadable)."""
    try:
        with open(path, encoding="ascii") as fh:
            text = fh.read().strip()
    except (OSError, UnicodeDecodeError):
        return None
    try:
        return float(int(text))
    except ValueError:
        return None  # "max": no limit


def _groups() -> tuple[list[str], list[str]]:
    """Return the path of this process's cgroup v2 group and v1 memory group, as parts."""
    v2 = v1 = ""
    try:
        with open("/proc/self/cgroup", encoding="utf-8") as fh:
            for line in fh:
                _, controllers, path = [*line.rstrip("\n").split(":", 2), "", ""][:3]
                if controllers == "":
                    v2 = path
                elif "memory" in controllers.split(","):
                    v1 = path
    except OSError:
        pass
    return _parts(v2), _parts(v1)


def _parts(path: str) -> list[str]:
    return [p for p in path.split("/") if p and p != ".."]


def _least_room(base: str, parts: list[str], limit_file: str, usage_file: str) -> float | None:
    """Return the least ``limit - usage`` over the group ``parts`` and its parents."""
    free: float | None = None
    for depth in range(len(parts), -1, -1):
        here = os.path.join(base, *parts[:depth])
        limit = _read_number(os.path.join(here, limit_file))
        if limit is not None and limit < 2.0**60:  # v1 writes a huge number for "no limit"
            used = _read_number(os.path.join(here, usage_file)) or 0.0
            left = max(0.0, limit - used)
            free = left if free is None else min(free, left)
    return free


def _cgroup_free(root: str) -> float | None:
    """Return the memory left under this process's cgroup limit (v2, else v1), if any.

    cgroup v2: ``memory.max - memory.current`` of the process's group (from
    ``/proc/self/cgroup``) and of its parents; cgroup v1: ``memory.limit_in_bytes -
    memory.usage_in_bytes`` of its memory group and parents. ``None`` when there is no limit.
    """
    v2, v1 = _groups()
    free = _least_room(root, v2, "memory.max", "memory.current")
    if free is not None:
        return free
    memory = os.path.join(root, "memory")
    return _least_room(memory, v1, "memory.limit_in_bytes", "memory.usage_in_bytes")


def available_memory(cgroup_root: str | None = None) -> float:
    """Return the memory available to this process: ``MemAvailable``, min the cgroup's.

    Parameters
    ----------
    cgroup_root : str, optional
        Root of the cgroup file system (default :data:`CGROUP_ROOT`, read at the call); a
        test points it at a directory of its own.

    Returns
    -------
    float
        Bytes: ``MemAvailable`` (else the free pages, else 8 GiB), or the room left under
        the cgroup limit if that is smaller.
    """
    avail: float | None = None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        avail = None
    if avail is None:
        try:
            avail = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            avail = 8.0 * 2**30
    cgroup = _cgroup_free(CGROUP_ROOT if cgroup_root is None else cgroup_root)
    return avail if cgroup is None else min(avail, cgroup)


def limit_value(limit: object, name: str) -> float:
    """Check an explicit memory limit: a number ``> 0`` (``inf``: no limit)."""
    try:
        value = _checks.real(limit, name)
    except TypeError:
        raise _checks.fail(name, limit, "must be a number of bytes > 0") from None
    if not value > 0.0:  # NaN, zero, negative, -inf
        raise _checks.fail(name, limit, "must be a number of bytes > 0 (inf: no limit)")
    return value
