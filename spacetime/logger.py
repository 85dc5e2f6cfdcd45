"""Training logs: one CSV row per iteration and TensorBoard scalars.

``log.csv`` has an ``iteration`` column and one column per metric name
(namespaced as in :mod:`spacetime.ppo`: ``charts/…``, ``losses/…``,
``eval/…``, ``perf/…``); metrics missing from an iteration (evaluations run
every few iterations) are left empty.  When a new metric appears the file is
rewritten (atomically) with the wider header.  Resumed runs append.
TensorBoard event files go to ``tensorboard/`` (view with ``tensorboard --logdir RUN``;
the tensorboard package itself is not needed to write them).
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

from eemc.files import atomic_write


class TrainingLogger:
    def __init__(self, run_dir: str | Path, resume: bool, tensorboard: bool = True):
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.run_dir / "log.csv"
        self.columns: list[str] = ["iteration"]
        self.rows: list[dict] = []
        if resume and self.csv_path.is_file():
            with open(self.csv_path, newline="") as handle:
                reader = csv.DictReader(handle)
                self.columns = list(reader.fieldnames or ["iteration"])
                self.rows = list(reader)
        elif self.csv_path.exists():
            self.csv_path.unlink()
        self._handle = None
        self._writer = None
        self._tensorboard = None
        if tensorboard:
            try:
                import tensorflow as tf

                from tensorflow.core.framework import summary_pb2

                self._tensorboard = tf.summary.create_file_writer(str(self.run_dir / "tensorboard"))
                self._scalar_metadata = summary_pb2.SummaryMetadata(
                    plugin_data=summary_pb2.SummaryMetadata.PluginData(plugin_name="scalars")
                ).SerializeToString()
            except ImportError:
                self._tensorboard = None

    def _rewrite(self) -> None:
        if self._handle is not None:
            self._handle.close()
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=self.columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(self.rows)
        with atomic_write(self.csv_path, newline="") as handle:
            handle.write(buffer.getvalue())
        self._handle = open(self.csv_path, "a", newline="")
        self._writer = csv.DictWriter(self._handle, fieldnames=self.columns, extrasaction="ignore")

    def log(self, iteration: int, metrics: dict[str, float]) -> None:
        row = {"iteration": iteration, **{k: f"{v:.6g}" for k, v in metrics.items()}}
        new_columns = [k for k in metrics if k not in self.columns]
        self.rows = [r for r in self.rows if int(float(r["iteration"])) < iteration]
        self.rows.append(row)
        if new_columns or self._writer is None:
            self.columns.extend(sorted(new_columns))
            self._rewrite()
        else:
            self._writer.writerow(row)
            self._handle.flush()
        if self._tensorboard is not None:
            import tensorflow as tf

            with self._tensorboard.as_default():
                for key, value in metrics.items():
                    # tf.summary.write with the "scalars" plugin tag is what
                    # tf.summary.scalar writes, without needing the tensorboard package.
                    tf.summary.write(key, tf.constant(float(value)), step=iteration,
                                     metadata=self._scalar_metadata)
            self._tensorboard.flush()

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None
        if self._tensorboard is not None:
            self._tensorboard.close()
