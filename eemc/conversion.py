"""Convert BVH files to DeepMimic motion files, one or a whole folder in parallel (thesis §5.7.1).

``python -m eemc convert`` is a thin wrapper around :func:`convert_file` and
:func:`convert_directory`.  Output files are written atomically, so a failed
or interrupted conversion leaves no partial file behind.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from eemc.cycles import LoopConfig, loop_motion
from eemc.errors import InputError
from eemc.motion import Motion, save_motion


def convert_motion(path: str | os.PathLike, loop: LoopConfig | None = None,
                   skeleton_map=None) -> Motion:
    """The humanoid3d Motion of a BVH file, cut to a seamless loop when ``loop`` is given;
    ``skeleton_map`` (an :class:`eemc.skeletons.SkeletonMap`) says which joints play which
    part (None: the first built-in map that fits).

    Raises:
        InputError: naming the file, for anything that cannot be converted.
    """
    from eemc.retarget import bvh_file_to_motion

    motion = bvh_file_to_motion(path, skeleton_map)
    if loop is not None:
        try:
            motion, _ = loop_motion(motion, loop)
        except InputError as exc:
            raise InputError(str(exc), path) from None
    return motion


def convert_file(source: str | os.PathLike, target: str | os.PathLike,
                 loop: LoopConfig | None = None, skeleton_map=None) -> Motion:
    """Convert BVH ``source`` to DeepMimic motion JSON ``target`` (written atomically)."""
    motion = convert_motion(source, loop, skeleton_map)
    save_motion(motion, target)
    return motion


@dataclass
class BatchResult:
    """Outcome of :func:`convert_directory`."""

    converted: list[Path] = field(default_factory=list)
    """Output files written."""
    failed: list[tuple[Path, str]] = field(default_factory=list)
    """(input file, reason) for every clip not converted."""
    seconds: float = 0.0
    """Wall-clock time of the whole batch."""

    def summary(self) -> str:
        """A few lines: counts, time, and one line per failure."""
        total = len(self.converted) + len(self.failed)
        lines = [f"converted {len(self.converted)} of {total} BVH files in {self.seconds:.1f} s; "
                 f"{len(self.failed)} failed"]
        lines += [f"  failed: {reason}" for _, reason in sorted(self.failed)]
        return "\n".join(lines)


def _convert_job(job: tuple) -> tuple[str, str | None]:
    """Worker: convert one file; (source, None) on success, (source, reason) on failure."""
    source, target, loop, skeleton_map = job
    try:
        convert_file(source, target, loop, skeleton_map)
    except InputError as exc:
        return source, str(exc)
    except Exception as exc:  # noqa: BLE001 - a batch reports every failure and goes on
        return source, f"{source}: unexpected {exc.__class__.__name__}: {exc}"
    return source, None


def find_bvh_files(input_dir: str | os.PathLike) -> list[Path]:
    """Every ``*.bvh`` file under ``input_dir`` (recursively), sorted.

    Raises:
        InputError: if the folder does not exist or holds no BVH file.
    """
    folder = Path(input_dir)
    if not folder.is_dir():
        raise InputError("input folder not found", folder)
    files = sorted(p for p in folder.rglob("*") if p.suffix.lower() == ".bvh" and p.is_file())
    if not files:
        raise InputError("no .bvh files in this folder or below it", folder)
    return files


def convert_directory(input_dir: str | os.PathLike, output_dir: str | os.PathLike,
                      jobs: int | None = None, loop: LoopConfig | None = None,
                      progress: bool = True, skeleton_map=None, backend: str = "local",
                      address: str | None = None) -> BatchResult:
    """Convert every BVH under ``input_dir`` to ``output_dir`` (same relative paths, ``.json``).

    Runs ``jobs`` worker processes (default: every CPU core) with a tqdm progress
    bar on stderr when ``progress``; ``backend`` "ray" runs each file as a Ray task
    instead (:func:`eemc.parallel.process_map`; ``address`` joins a running Ray, whose
    machines must see both folders).  Every file ends up either converted or in
    :attr:`BatchResult.failed` with its reason.
    """
    from tqdm import tqdm

    start = time.perf_counter()
    input_dir, output_dir = Path(input_dir), Path(output_dir)
    sources = find_bvh_files(input_dir)
    work = [(str(s), str(output_dir / s.relative_to(input_dir).with_suffix(".json")), loop,
             skeleton_map) for s in sources]
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(work)))
    result = BatchResult()
    bar = tqdm(total=len(work), unit="clip", desc="convert", disable=not progress)
    try:
        if backend != "local":
            from eemc.parallel import process_map

            _collect(process_map(_convert_job, work, jobs, backend=backend, address=address),
                     work, result, bar)
        elif jobs == 1:
            outcomes = map(_convert_job, work)
            _collect(outcomes, work, result, bar)
        else:
            import multiprocessing

            with multiprocessing.get_context("spawn").Pool(jobs) as pool:
                _collect(pool.imap_unordered(_convert_job, work, chunksize=4), work, result, bar)
    finally:
        bar.close()
    result.seconds = time.perf_counter() - start
    return result


def _collect(outcomes, work, result: BatchResult, bar) -> None:
    target_of = {source: Path(target) for source, target, *_ in work}
    for source, reason in outcomes:
        if reason is None:
            result.converted.append(target_of[source])
        else:
            result.failed.append((Path(source), reason))
        bar.update(1)
