"""Property-based fuzzing of every reader (issue 18): whatever the bytes, a parsed object
or our one-line error (InputError), never another exception, a hang or a partial file.

Each reader gets mutations of a valid file of its kind: random bytes, the file cut
short, bytes flipped, lines dropped, and (for JSON) any value anywhere replaced by
any JSON value.  ``EEMC_FUZZ_EXAMPLES`` sets the examples per reader (default 40 in
the suite; e.g. ``EEMC_FUZZ_EXAMPLES=2000 python -m pytest tests/test_fuzz.py`` by
hand); the counts tried are printed with ``-s``.  The runs are derandomised, so CI
tries the same inputs every time.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from eemc.errors import InputError  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).parent / "fixtures"
EXAMPLES = int(os.environ.get("EEMC_FUZZ_EXAMPLES", "40"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])
TRIED: dict[str, int] = {}

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                               max_size=4),
    max_leaves=8)


def _replace_somewhere(data, draw_value, draw_index):
    """``data`` (parsed JSON) with one value, anywhere in it, replaced."""
    if isinstance(data, list) and data and draw_index(2) == 0:
        i = draw_index(len(data))
        data[i] = _replace_somewhere(data[i], draw_value, draw_index)
        return data
    if isinstance(data, dict) and data and draw_index(2) == 0:
        key = sorted(data)[draw_index(len(data))]
        data[key] = _replace_somewhere(data[key], draw_value, draw_index)
        return data
    return draw_value()


@st.composite
def mutated(draw, seed: bytes, json_text: bool):
    """Bytes derived from ``seed`` by one of the mutations in the module docstring."""
    kind = draw(st.sampled_from(["random", "truncate", "flip", "drop_line"]
                                + (["json_value"] if json_text else [])))
    if kind == "random":
        return draw(st.binary(max_size=400))
    if kind == "truncate":
        return seed[:draw(st.integers(0, len(seed)))]
    if kind == "flip":
        data = bytearray(seed)
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] = draw(st.integers(0, 255))
        return bytes(data)
    if kind == "drop_line":
        lines = seed.split(b"\n")
        del lines[draw(st.integers(0, len(lines) - 1))]
        return b"\n".join(lines)
    parsed = json.loads(seed)
    changed = _replace_somewhere(parsed, lambda: draw(JSON_VALUES),
                                 lambda n: draw(st.integers(0, n - 1)))
    return json.dumps(changed, allow_nan=True).encode()


def check_reader(name: str, read, path: Path, content: bytes) -> None:
    """``read(path)`` on ``content``: returns, or raises a one-line InputError; the
    folder holds nothing new afterwards."""
    path.write_bytes(content)
    before = sorted(p.name for p in path.parent.iterdir())
    TRIED[name] = TRIED.get(name, 0) + 1
    try:
        read(path)
    except InputError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
    assert sorted(p.name for p in path.parent.iterdir()) == before


def _small_motion_json() -> bytes:
    data = json.loads((FIXTURES / "bandai" / "converted" / "dataset-1_walk_normal_001.json").read_text())
    data["Frames"] = data["Frames"][:12]
    return json.dumps(data).encode()


MOTION = _small_motion_json()
BVH = (FIXTURES / "tiny.bvh").read_bytes()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    print("\nfuzz inputs tried: " + ", ".join(f"{k} {v}" for k, v in sorted(TRIED.items())))


@SETTINGS
@given(content=mutated(MOTION, json_text=True))
def test_deepmimic_motion_reader(folder, content):
    from eemc.loading import load_any_motion

    check_reader("motion json", load_any_motion, folder / "motion.json", content)


@SETTINGS
@given(content=mutated(BVH, json_text=False))
def test_bvh_reader(folder, content):
    from eemc.bvh import read_bvh

    check_reader("bvh", read_bvh, folder / "clip.bvh", content)


def _records_json() -> bytes:
    from eemc.lma import extract_lma_records, records_to_json
    from eemc.motion import Motion

    motion = Motion.from_frame_vectors(
        __import__("numpy").array(json.loads(MOTION)["Frames"], dtype=float), loop=False)
    return records_to_json(extract_lma_records(motion)[:2]).encode()


RECORDS = _records_json()


@SETTINGS
@given(content=mutated(RECORDS, json_text=True))
def test_feature_listing_reader(folder, content):
    from eemc.lma import load_records

    check_reader("feature listing", load_records, folder / "features.json", content)


def _run_file() -> bytes:
    data = json.loads((REPO / "data" / "policies" / "deepmimic_walk.json").read_text())
    data["ckpt"] = str(REPO / data["ckpt"])
    return json.dumps(data).encode()


RUN_FILE = _run_file()


@SETTINGS
@given(content=mutated(RUN_FILE, json_text=True))
def test_run_file_reader(folder, content):
    from eemc.sim.policy_run import load_run_file

    check_reader("run file", load_run_file, folder / "run.json", content)


@pytest.fixture(scope="module")
def model_copy(tmp_path_factory):
    target = tmp_path_factory.mktemp("model") / "style"
    shutil.copytree(REPO / "models" / "style", target)
    return target


@SETTINGS
@given(content=mutated((REPO / "models" / "style" / "manifest.json").read_bytes(), json_text=True))
def test_model_manifest_reader(model_copy, content):
    from eemc.synthesis.style import load_style_model

    check_reader("model manifest", lambda path: load_style_model(path.parent),
                 model_copy / "manifest.json", content)


def _study_key() -> bytes:
    import tempfile

    from eemc.study.sheets import (CLIP_TYPES, STUDY_EMOTIONS, ClipInfo, StudyKey,
                                   default_answer_options, save_key)

    clips = {f"clip_{i:02d}": ClipInfo(f"clip_{i:02d}", f"clip_{i:02d}.mp4", t, e)
             for i, (t, e) in enumerate((t, e) for t in CLIP_TYPES[:2] for e in STUDY_EMOTIONS[:2])}
    key = StudyKey(emotions=tuple(STUDY_EMOTIONS[:2]),
                   answer_options=default_answer_options(STUDY_EMOTIONS[:2]), clips=clips, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        save_key(key, Path(tmp) / "key.json")
        return (Path(tmp) / "key.json").read_bytes()


STUDY_KEY = _study_key()


@SETTINGS
@given(content=mutated(STUDY_KEY, json_text=True))
def test_study_key_reader(folder, content):
    from eemc.study.sheets import load_key

    check_reader("study key", load_key, folder / "key.json", content)


def _study_answers() -> tuple[bytes, object]:
    import tempfile

    from eemc.study.sheets import load_key, write_answers
    from eemc.study.synthetic import synthetic_answers

    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "key.json").write_bytes(STUDY_KEY)
        key = load_key(Path(tmp) / "key.json")
        means = {name: 3.0 for name in {c.clip_type for c in key.clips.values()}}
        write_answers(Path(tmp) / "answers.csv",
                      synthetic_answers(key, agreement_mean=means, identification_accuracy=0.5,
                                        seed=0)[:6])
        return (Path(tmp) / "answers.csv").read_bytes(), key


ANSWERS, ANSWER_KEY = _study_answers()


@SETTINGS
@given(content=mutated(ANSWERS, json_text=False))
def test_study_answer_sheet_reader(folder, content):
    from eemc.study.sheets import load_answers

    check_reader("study answers", lambda path: load_answers(path, ANSWER_KEY),
                 folder / "answers.csv", content)
