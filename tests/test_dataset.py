"""Mass extraction and labelling (eemc.dataset) and the feature analysis, on tiny made-up trees."""
import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from eemc import dataset, emotions, lma
from eemc.errors import InputError
from eemc.motion import load_motion

CLIPS_1 = ["dataset-1_walk_normal_001", "dataset-1_run_angry_001", "dataset-1_dash_sad_001",
           "dataset-1_walk-back_happy_001", "dataset-1_walk_feminine_001",
           "dataset-1_dance-short_normal_001"]
CLIPS_2 = ["dataset-2_walk_youthful_003", "dataset-2_walk-turn-left_exhausted_010",
           "dataset-2_run_masculine_002"]
CONTENTS_1 = ["dataset-1_walk", "dataset-1_run", "dataset-1_dash", "dataset-1_walk-back",
              "dataset-1_walk-left", "dataset-1_walk-right", "dataset-1_bow", "dataset-1_bye",
              "dataset-1_guide", "dataset-1_byebye", "dataset-1_respond", "dataset-1_call",
              "dataset-1_punch", "dataset-1_kick", "dataset-1_slash", "dataset-1_dance-long",
              "dataset-1_dance-short"]
STYLES_1 = ["normal", "happy", "sad", "angry", "proud", "not-confident", "masculinity",
            "feminine", "childish", "old", "tired", "active", "musical", "giant", "chimpira"]
CONTENTS_2 = ["walk", "walk-turn-left", "walk-turn-right", "run"]
STYLES_2 = ["active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful"]


def make_tree(root: Path, with_sidecars=True) -> Path:
    """A Bandai-like folder: empty .bvh files (a fake loader reads them), sidecars, cfg."""
    for number, clips, contents, styles in ((1, CLIPS_1, CONTENTS_1, STYLES_1),
                                            (2, CLIPS_2, CONTENTS_2, STYLES_2)):
        top = root / f"Bandai-Namco-Research-Motiondataset-{number}"
        (top / "data").mkdir(parents=True)
        (top / "cfg").mkdir()
        prefix = f"dataset-{number}_"
        contents = [c if c.startswith(prefix) else prefix + c for c in contents]
        styles = [prefix + s for s in styles]
        (top / "cfg" / "content_label.txt").write_text("\n".join(contents))
        (top / "cfg" / "style_label.txt").write_text("\n".join(styles))
        for clip in clips:
            (top / "data" / f"{clip}.bvh").write_text("")
            _, content, style, _ = clip.split("_")
            if with_sidecars:
                (top / "data" / f"{clip}.json").write_text(json.dumps(
                    {"content": contents.index(prefix + content),
                     "style": styles.index(prefix + style)}))
    return root


def walk_loader(path: Path):
    """Every clip is pybullet_data's walk, cut to a length that depends on the clip."""
    import pybullet_data

    walk = load_motion(Path(pybullet_data.getDataPath()) / "data" / "motions"
                       / "humanoid3d_walk.txt")
    return walk.slice(0, 20 + len(path.stem) % 17)


def failing_loader(path: Path):
    if "run_angry" in path.stem:
        raise InputError("cannot convert this clip", path)
    return walk_loader(path)


def test_parse_clip_name():
    clip = dataset.parse_clip_name("/x/dataset-1_walk-back_not-confident_001.bvh")
    assert (clip.dataset, clip.content, clip.style, clip.emotion) == (
        1, "walk-back", "not-confident", "Afraid")
    assert clip.pad == (-0.6, 0.7, -0.8) and not clip.is_core
    assert dataset.parse_clip_name("dataset-2_run_feminine_004.bvh").emotion is None
    with pytest.raises(InputError, match="not a Bandai clip name"):
        dataset.parse_clip_name("walk.bvh")
    with pytest.raises(InputError, match="unknown style"):
        dataset.parse_clip_name("dataset-2_walk_giant_001.bvh")


def test_find_clips_keeps_labelled_locomotion(tmp_path):
    root = make_tree(tmp_path)
    ids = [c.clip_id for c in dataset.find_clips(root)]
    assert ids == sorted(["dataset-1_walk_normal_001", "dataset-1_run_angry_001",
                          "dataset-1_dash_sad_001", "dataset-1_walk-back_happy_001"] + CLIPS_2)
    core = [c.clip_id for c in dataset.find_clips(root, dataset.CORE_CONTENTS)]
    assert "dataset-1_walk-back_happy_001" not in core and len(core) == 5
    everything = [c.clip_id for c in dataset.find_clips(root, include_unlabelled=True)]
    assert "dataset-1_walk_feminine_001" in everything
    assert "dataset-1_dance-short_normal_001" not in everything


def test_find_clips_checks_the_sidecar(tmp_path):
    root = make_tree(tmp_path)
    sidecar = root / "Bandai-Namco-Research-Motiondataset-1" / "data" / "dataset-1_run_angry_001.json"
    sidecar.write_text(json.dumps({"content": 0, "style": 3}))   # walk, angry
    with pytest.raises(InputError, match="do not match"):
        dataset.find_clips(root)
    with pytest.raises(InputError, match="not a folder"):
        dataset.find_clips(tmp_path / "missing")


def test_build_labels_every_feature_set(tmp_path):
    root = make_tree(tmp_path / "bandai")
    out = tmp_path / "data" / "lma.csv.gz"
    summary = dataset.build_dataset(root, out, jobs=1, loader=walk_loader, command="test")
    table = dataset.read_dataset(out)
    assert list(table.columns) == list(dataset.COLUMNS)
    assert summary.num_clips == 7 and summary.num_rows == len(table)
    for clip_id, rows in table.groupby("clip_id"):
        clip = dataset.parse_clip_name(clip_id + ".bvh")
        assert set(rows["emotion"]) == {clip.emotion}
        assert np.allclose(rows[["P", "A", "D"]].to_numpy(), clip.pad)
        expected = lma.extract_lma_feature_sets(walk_loader(Path(clip_id + ".bvh")))
        assert list(rows["frame_counter"]) == list(expected.frame_counters)
        np.testing.assert_allclose(rows[list(lma.FEATURE_NAMES)].to_numpy(), expected.features,
                                   rtol=1e-5)
    manifest = json.loads(dataset.manifest_path_for(out).read_text())
    assert manifest["sha256"] == dataset.sha256_of_file(out)
    assert manifest["num_rows"] == len(table) and manifest["command"] == "test"
    assert manifest["rows_per_emotion"] == table["emotion"].value_counts().to_dict()
    assert manifest["data_source"]["licence"] == "CC BY-NC 4.0"
    assert lma.LMAConfig.from_dict(manifest["lma_config"]) == lma.LMAConfig()
    assert manifest["skipped_clips"] == []
    with gzip.open(out, "rt") as handle:
        assert handle.readline().strip().split(",") == list(dataset.COLUMNS)


def test_build_is_deterministic_and_keeps_unlabelled_on_request(tmp_path):
    root = make_tree(tmp_path / "bandai")
    first, second = tmp_path / "a.csv.gz", tmp_path / "b.csv.gz"
    dataset.build_dataset(root, first, jobs=1, loader=walk_loader, include_unlabelled=True)
    dataset.build_dataset(root, second, jobs=1, loader=walk_loader, include_unlabelled=True)
    assert first.read_bytes() == second.read_bytes()
    everything = dataset.read_dataset(first, labelled_only=False)
    unlabelled = everything[everything["emotion"] == ""]
    assert set(unlabelled["style"]) == {"feminine"} and unlabelled["P"].isna().all()
    assert (dataset.read_dataset(first)["emotion"] != "").all()
    core = dataset.read_dataset(first, contents=dataset.CORE_CONTENTS)
    assert set(core["content"]) <= set(dataset.CORE_CONTENTS)


def test_build_in_parallel_gives_the_same_bytes(tmp_path):
    root = make_tree(tmp_path / "bandai")
    serial, parallel = tmp_path / "s.csv.gz", tmp_path / "p.csv.gz"
    dataset.build_dataset(root, serial, jobs=1, loader=walk_loader)
    dataset.build_dataset(root, parallel, jobs=2, loader=walk_loader)
    assert serial.read_bytes() == parallel.read_bytes()


def test_a_clip_that_fails_is_skipped_and_listed(tmp_path):
    root = make_tree(tmp_path / "bandai")
    out = tmp_path / "d.csv.gz"
    summary = dataset.build_dataset(root, out, jobs=1, loader=failing_loader)
    assert [s["clip_id"] for s in summary.skipped] == ["dataset-1_run_angry_001"]
    assert "cannot convert" in summary.skipped[0]["reason"]
    assert "Angry" not in dataset.read_dataset(out)["emotion"].values


def test_bad_output_and_empty_folder(tmp_path):
    root = make_tree(tmp_path / "bandai")
    with pytest.raises(InputError, match="csv.gz"):
        dataset.build_dataset(root, tmp_path / "d.parquet", loader=walk_loader)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no Bandai"):
        dataset.build_dataset(tmp_path / "empty", tmp_path / "d.csv.gz", loader=walk_loader)
    (tmp_path / "junk.csv.gz").write_bytes(b"not gzip")
    with pytest.raises(InputError):
        dataset.read_dataset(tmp_path / "junk.csv.gz")


def test_default_loader_in_worker_processes(tmp_path, deepmimic_walk):
    """The real BVH loader (eemc.retarget) in 2 worker processes, on BVH files we write."""
    export = pytest.importorskip("eemc.export")
    retarget = pytest.importorskip("eemc.retarget")
    folder = tmp_path / "bandai" / "data"
    folder.mkdir(parents=True)
    names = ["dataset-2_walk_normal_001", "dataset-2_run_active_002"]
    for i, name in enumerate(names):
        export.export_motion_bvh(deepmimic_walk.slice(i, None), folder / f"{name}.bvh")
    out = tmp_path / "d.csv.gz"
    summary = dataset.build_dataset(tmp_path / "bandai", out, jobs=2)
    assert summary.skipped == [] and set(summary.rows_per_emotion) == {"Neutral", "Active"}
    table = dataset.read_dataset(out)
    for name in names:
        expected = lma.extract_lma_features(retarget.bvh_file_to_motion(folder / f"{name}.bvh"))
        rows = table[table["clip_id"] == name][list(lma.FEATURE_NAMES)].to_numpy()
        np.testing.assert_allclose(rows, expected, rtol=1e-5, atol=1e-9)
    # the humanoid BVH round trip keeps the motion, so the features are the walk's
    walk = table[table["clip_id"] == names[0]][list(lma.FEATURE_NAMES)].to_numpy()
    np.testing.assert_allclose(walk, lma.extract_lma_features(deepmimic_walk), rtol=1e-4,
                               atol=1e-4)


def test_feature_analysis(tmp_path):
    from eemc import feature_analysis

    root = make_tree(tmp_path / "bandai")
    out = tmp_path / "d.csv.gz"
    dataset.build_dataset(root, out, jobs=1, loader=walk_loader)
    analysis = feature_analysis.analyse_dataset_file(out, tmp_path / "c.csv", tmp_path / "c.png")
    corr = analysis.correlations
    assert corr.shape == (28, 28) and list(corr.columns[-3:]) == ["P", "A", "D"]
    finite = corr.to_numpy()[np.isfinite(corr.to_numpy())]
    assert np.all(np.abs(finite) <= 1 + 1e-9)
    assert (tmp_path / "c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "max_hand_distance" in feature_analysis.format_summary(analysis)


def test_emotions_of_every_thesis_row_are_reachable():
    labelled = {e for styles in emotions.STYLE_EMOTIONS.values() for e in styles.values() if e}
    assert labelled == set(emotions.EMOTIONS)


BANDAI_FIXTURES = Path(__file__).parent / "fixtures" / "bandai"


@pytest.mark.skipif(not any(BANDAI_FIXTURES.glob("dataset-*.bvh")),
                    reason="no Bandai fixture clips under tests/fixtures/bandai")
def test_build_on_the_bandai_fixture_clips(tmp_path):
    """Real Bandai clips through the real converter: labelled, finite, plausible."""
    pytest.importorskip("eemc.retarget")
    out = tmp_path / "d.csv.gz"
    clips = dataset.find_clips(BANDAI_FIXTURES)
    summary = dataset.build_dataset(BANDAI_FIXTURES, out, jobs=1)
    assert summary.skipped == [] and summary.num_clips == len(clips)
    table = dataset.read_dataset(out)
    assert set(table["emotion"]) == {c.emotion for c in clips}
    features = table[list(lma.FEATURE_NAMES)].to_numpy()
    assert np.all(np.isfinite(features)) and np.all(features >= 0)
    for clip in clips:
        motion = dataset.default_loader(clip.path)
        rows = table[table["clip_id"] == clip.clip_id]
        assert len(rows) == (motion.num_frames // 5)
        # the head travels with the body: mean neck speed near the root's ground speed
        neck = rows["neck_speed"].mean()
        assert neck == pytest.approx(motion.root_speed(), rel=0.35), clip.clip_id
