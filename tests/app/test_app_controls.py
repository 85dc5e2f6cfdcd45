"""The engine's controls of issue 20, headless: the method selector, compare, Reset to baseline,
the reference toggle, pause, saving the edit (a BVH source goes back on its own rig), and
opening a file in the background."""
from __future__ import annotations

import queue
import threading

import numpy as np
import pytest

from eemc.app.config import LiveConfig
from eemc.app.headless import run_headless
from eemc.app.messages import EditSaved, Failure, Showing, SourceFailed, SourceOpened, drain
from eemc.app.models import MethodModels
from eemc.app.sources import KinematicSource, load_source, open_in_background
from eemc.bvh import read_bvh
from eemc.emotions import PRESETS
from eemc.errors import InputError
from eemc.motion import load_motion
from tests.app.test_app_engine import REPO, WALK, StubGenerator

BANDAI_BVH = REPO / "tests" / "fixtures" / "bandai" / "dataset-1_walk_normal_001.bvh"


@pytest.fixture(scope="module")
def walk():
    return load_motion(WALK)


class Script:
    """Runs ``steps`` one after the other from ``on_tick``; a step returns True when done."""

    def __init__(self, *steps):
        self.steps = list(steps)
        self.seen: dict = {}

    def __call__(self, engine, info, now):
        if self.steps and self.steps[0](engine, now, self.seen):
            self.steps.pop(0)


def _edit_once(engine, now, seen):
    if engine.confirm_enabled and "request" not in seen:
        seen["request"] = engine.request_edit(PRESETS["Sad"], 0.8)
    return engine.applied is not None


def test_method_compare_reset_reference_and_pause(walk):
    stub = StubGenerator(walk)

    def switch(engine, now, seen):
        seen["switched"] = engine.set_method("direct")
        seen["switch_state"] = engine.state()
        return True

    def wait_for_direct(engine, now, seen):
        return engine.applied is not None and engine.applied.method == "direct"

    def compare(engine, now, seen):
        seen["edit"] = engine.edit_result.motion
        engine.compare(True)
        seen["comparing"] = (engine.state(), engine.character.current is engine.character.baseline)
        engine.compare(False)
        seen["edit_again"] = engine.character.current is seen["edit"]
        engine.show_reference(False)
        seen["reference_hidden"] = engine.state().reference_shown
        return True

    def reference_back(engine, now, seen):
        seen["reference_pose_hidden"] = engine.last_reference_pose
        engine.show_reference(True)
        engine.set_paused(True, now)
        seen["paused"] = (engine.state().animation, engine.playback_seconds, now)
        return True

    def paused(engine, now, seen):
        if now - seen["paused"][2] < 0.3:
            return False
        seen["held"] = engine.playback_seconds
        engine.set_paused(False, now)
        engine.reset_to_baseline()
        seen["reset"] = (engine.state(), engine.applied, engine.edit_result,
                         engine.character.current is engine.character.baseline)
        return True

    script = Script(_edit_once, switch, wait_for_direct, compare, reference_back, paused)
    summary = run_headless(KinematicSource(WALK, walk), LiveConfig(method="ae", show_reference=True),
                           seconds=5.0, on_tick=script, generator_factory=lambda: stub)
    seen = script.seen
    assert not script.steps and not summary.failures
    assert seen["switched"] is not None                       # the edit shown is made again
    assert seen["switch_state"].method == "direct" and seen["switch_state"].synthesis == "synthesizing"
    state, shows_baseline = seen["comparing"]
    assert state.showing is Showing.COMPARING and shows_baseline and seen["edit_again"]
    assert seen["reference_hidden"] is False and seen["reference_pose_hidden"] is None
    animation, playback, _ = seen["paused"]
    assert animation == "paused" and seen["held"] == playback  # the clock stood still
    state, applied, result, shows_baseline = seen["reset"]
    assert state.showing is Showing.BASELINE and applied is None and result is None
    assert shows_baseline and state.reference_shown
    assert stub.calls[-2] == PRESETS["Sad"]   # then the reference: the baseline's reading


def test_saving_a_bvh_edit_puts_it_back_on_the_source_rig(tmp_path):
    source = load_source(BANDAI_BVH)
    stub = StubGenerator(source.motion)
    out_bvh, out_json = tmp_path / "sad.bvh", tmp_path / "sad.json"

    def save(engine, now, seen):
        with pytest.raises(InputError, match="folder"):
            engine.save_edit(tmp_path / "missing" / "x.bvh")
        engine.save_edit(out_bvh)
        engine.join_save(60)
        engine.save_edit(out_json)
        engine.join_save(60)
        seen["shown"] = engine.edit_result.motion
        seen["messages"] = [m for m in drain(engine.messages) if isinstance(m, (EditSaved, Failure))]
        return True

    def refuse_before(engine, now, seen):
        if engine.ready and "refused" not in seen:
            with pytest.raises(InputError, match="no edit to save"):
                engine.save_edit(out_json)
            seen["refused"] = True
        return _edit_once(engine, now, seen)

    script = Script(refuse_before, save)
    run_headless(source, LiveConfig(method="ae"), seconds=source.motion.duration + 2.0,
                 on_tick=script, generator_factory=lambda: stub)
    seen = script.seen
    assert not script.steps
    assert [type(m) for m in seen["messages"]] == [EditSaved, EditSaved], seen["messages"]
    original = read_bvh(BANDAI_BVH)
    written = read_bvh(out_bvh)
    assert written.joint_names == original.joint_names and written.channels == original.channels
    saved = load_motion(out_json)
    assert saved.num_frames == seen["shown"].num_frames
    assert np.abs(saved.root_positions - seen["shown"].root_positions).max() < 1e-6
    for path in (out_bvh, out_json):
        assert path.with_suffix(".synthesis.json").is_file()


def test_opening_in_the_background_reports_either_way(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nnonsense\n")
    outbox: queue.Queue = queue.Queue()
    for path in (bad, tmp_path / "absent.json", WALK):
        open_in_background(path, outbox).join(60)
    failed_bad, failed_absent, opened = (outbox.get_nowait() for _ in range(3))
    assert isinstance(failed_bad, SourceFailed) and failed_bad.message.startswith(str(bad))
    assert isinstance(failed_absent, SourceFailed) and "not found" in failed_absent.message
    assert isinstance(opened, SourceOpened) and isinstance(opened.source, KinematicSource)
    assert "\n" not in failed_bad.message
    assert not any(t.name == "eemc-live-open" for t in threading.enumerate())


def test_a_method_that_cannot_load_says_why_once(tmp_path):
    methods = MethodModels(generator_folder=str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match="motion synthesis unavailable \\(direct\\)"):
        methods.load("direct")
    assert not methods.available("direct") and "nowhere" in methods.error("direct")
    assert methods.available("ae")                   # not tried yet
    assert methods.style_model() is not None         # the shipped style layers
    with pytest.raises(InputError):
        methods.load("nonsense")


def test_the_sessions_generator_answers_for_its_own_folder():
    """The synthesizer asks the session's models for the generator's LMA settings and
    feature units: a session on the thesis's 25-feature generators fits its rules in their
    units, not the default folder's 49."""
    from eemc.app.models import Models
    from eemc.generators import THESIS_MODEL_DIR, load_generator
    from eemc.synthesis.lma_target import generator_lma_config, generator_units

    models = Models(None, MethodModels(generator_folder=str(THESIS_MODEL_DIR)))
    direct = load_generator("direct", THESIS_MODEL_DIR)
    centre, scale = generator_units(models, "direct")
    assert centre.shape == scale.shape == (len(direct.feature_names),) == (25,)
    np.testing.assert_allclose(scale, direct.scaler.scale)
    assert generator_lma_config(models, "direct") == generator_lma_config(direct, "direct")
    assert generator_lma_config(models, "style") == generator_lma_config(None, "style")
    np.testing.assert_allclose(models((0.1, -0.2, 0.3), "direct"), direct.generate((0.1, -0.2, 0.3)))
