"""The Ray backend of eemc.parallel.process_map (a local two-CPU Ray): the same results, in
the same order, as the local workers, for a plain function, a folder's conversion
(``convert --input-dir --backend ray``) and the dataset's extraction."""
from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from eemc import cli, dataset, parallel  # noqa: E402
from eemc.errors import InputError  # noqa: E402

BANDAI = Path(__file__).resolve().parent / "fixtures" / "bandai"


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    started = parallel.ensure_ray(num_cpus=2)
    yield
    if started:
        ray.shutdown()


def test_ray_tasks_give_the_local_results_in_order():
    # Ray workers import the function by module: a library function, not this test file's.
    tasks = list(range(12))
    local = list(parallel.process_map(math.factorial, tasks, 2, initializer=time.sleep,
                                      initargs=(0.0,)))
    on_ray = list(parallel.process_map(math.factorial, tasks, 2, initializer=time.sleep,
                                       initargs=(0.0,), backend="ray"))
    assert on_ray == local == [math.factorial(t) for t in tasks]
    with pytest.raises(InputError, match="backend must be one of local, ray"):
        list(parallel.process_map(math.factorial, tasks, 2, backend="spark"))


def test_a_folder_converts_to_the_same_files_on_ray(tmp_path, monkeypatch, capsys):
    source = tmp_path / "clips"
    (source / "sub").mkdir(parents=True)
    shutil.copy(BANDAI / "dataset-1_walk_sad_001.bvh", source)
    shutil.copy(BANDAI / "dataset-1_run_normal_001.bvh", source / "sub")
    monkeypatch.setattr(cli, "VERBS", {"convert": cli.VERBS["convert"]})
    outputs = {}
    for backend in ("local", "ray"):
        out = tmp_path / backend
        code = cli.main(["convert", "--input-dir", str(source), "--output-dir", str(out),
                         "--jobs", "2", "--quiet", "--backend", backend])
        assert code == 0, capsys.readouterr().err
        outputs[backend] = {p.relative_to(out): p.read_bytes() for p in out.rglob("*.json")}
    assert len(outputs["ray"]) == 2 and outputs["ray"] == outputs["local"]


def test_the_dataset_is_extracted_the_same_on_ray(tmp_path):
    tables = {}
    for backend in ("local", "ray"):
        out = tmp_path / f"{backend}.csv.gz"
        dataset.build_dataset(BANDAI, out, jobs=2, limit=2, backend=backend, command="test")
        tables[backend] = out.read_bytes()
    assert tables["ray"] == tables["local"]
