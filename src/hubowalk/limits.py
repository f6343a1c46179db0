"""Limits said up front: how much memory and disk a job will take, refused before it starts
when the machine cannot hold it.

The sizes are per sample (one sample of a plan at its rate; one control period of a
simulation), measured on the built-in KHR-3 (``/usr/bin/time -v`` peak resident size and file
size against the sample count, 2160 to 129600 samples, Linux x86-64, Python 3.11):

==========  ==================  =================
job         memory per sample   file per sample
==========  ==================  =================
plan        17 kB               0.6 kB
simulate    17 kB               1.6 kB
check       0.3 kB (0.6 used)   (a plan's samples, checked in memory)
==========  ==================  =================

on top of about 200 MB for the libraries. A job is refused when its estimate exceeds the
memory available now (``MemAvailable`` of ``/proc/meminfo``; the physical memory where that is
not known) or the free space of the output's file system, naming both.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from .errors import HubowalkError

#: bytes of memory and of output file per sample, by job (see the module doc)
PER_SAMPLE = {"plan": (17_000, 600), "simulate": (17_000, 1_600), "check": (600, 0)}
#: the libraries' own memory, bytes
BASE_MEMORY = 200_000_000


class LimitError(HubowalkError):
    """A job larger than the machine can hold."""


@dataclass(frozen=True)
class Estimate:
    """What a job would take: samples, bytes of memory, bytes of output file."""

    samples: int
    memory: int
    disk: int


def estimate(job: str, samples: float) -> Estimate:
    mem, disk = PER_SAMPLE[job]
    n = int(min(samples, 1e18))
    return Estimate(n, BASE_MEMORY + n * mem, n * disk)


def available_memory() -> int | None:
    """Bytes of memory available to a new job now, or None when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def free_disk(directory: str) -> int | None:
    try:
        st = os.statvfs(directory)
    except (OSError, AttributeError):
        return None
    return st.f_bavail * st.f_frsize


def size(n: float) -> str:
    """Bytes for people: 1.2 GB."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check(job: str, samples: float, output: str | None, memory: int | None = None,
          disk: int | None = None) -> Estimate:
    """Refuse (:class:`LimitError`) a job of ``samples`` samples writing ``output`` that
    would not fit in ``memory`` or on ``disk`` (bytes; default what this machine has)."""
    est = estimate(job, samples)
    memory = available_memory() if memory is None else memory
    if disk is None and output is not None:
        disk = free_disk(os.path.dirname(os.path.abspath(output)) or ".")
    what = f"{est.samples:,} samples"
    if memory is not None and est.memory > memory:
        raise LimitError(f"too large: {what} would need about {size(est.memory)} of memory, "
                         f"and {size(memory)} is available; lower the rate or shorten the "
                         "plan")
    if disk is not None and est.disk > disk:
        raise LimitError(f"too large: {what} would make a file of about {size(est.disk)}, "
                         f"and {size(disk)} is free on that disk")
    return est
