"""The application's engine (eemc.app.engine) run headless (eemc.app.headless): states, edits,
superseding, clips that end, both policy formats."""
from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from eemc.app.config import LiveConfig
from eemc.app.engine import LiveEngine
from eemc.app.headless import run_headless
from eemc.app.sources import KinematicSource, PolicySource, load_source
from eemc.emotions import PRESETS
from eemc.lma import extract_lma_features
from eemc.synthesis.lma_target import generator_lma_config
from eemc.motion import load_motion

REPO = Path(__file__).resolve().parents[2]
WALK = REPO / "data" / "motions" / "bandai_walk_neutral.json"


class StubGenerator:
    """PAD -> the walk's mean features scaled by arousal; optionally slow; counts its calls."""

    def __init__(self, motion, delay: float = 0.0):
        # The app hands the synthesizer its ``generate`` alone, which is read with the
        # shipped generators' LMA settings (their feature set).
        config = generator_lma_config(lambda pad, method: None, "ae")
        self.mean = extract_lma_features(motion, config).mean(axis=0)
        self.delay = delay
        self.calls: list[tuple] = []

    def generate(self, pad):
        self.calls.append(tuple(float(v) for v in pad))
        time.sleep(self.delay)
        return self.mean * (1.0 + 0.4 * float(pad[1]))


@pytest.fixture(scope="module")
def walk():
    return load_motion(WALK)


def link_positions(pose) -> np.ndarray:
    return np.array(pose.link_frames[0][0])


def test_a_session_reads_loops_and_applies_an_edit(walk):
    stub = StubGenerator(walk)
    seen: dict = {"states": [], "refused": False}

    def on_tick(engine, info, now):
        state = engine.state()
        if not seen["states"] or seen["states"][-1] != state.animation:
            seen["states"].append(state.animation)
        if not engine.confirm_enabled and not seen["refused"] and engine.ready:
            with pytest.raises(RuntimeError):
                engine.request_edit(PRESETS["Sad"])
            seen["refused"] = True
        if engine.confirm_enabled and "request" not in seen:
            seen["request"] = engine.request_edit(PRESETS["Sad"], 0.8)
            seen["before"] = link_positions(engine.last_pose)
        if engine.applied is not None:
            seen.setdefault("applied_at", engine.playback_seconds)
        if "applied_at" in seen and engine.playback_seconds > seen["applied_at"] + 0.6:
            seen.setdefault("difference", float(np.max(np.linalg.norm(
                link_positions(engine.last_pose) - link_positions(engine.last_reference_pose),
                axis=-1))))

    summary = run_headless(KinematicSource(WALK, walk),
                           LiveConfig(show_reference=True), seconds=4.0,
                           on_tick=on_tick, generator_factory=lambda: stub)
    assert seen["states"][:2] == ["first play", "looping"]
    assert seen["refused"]
    assert summary.edits == 1 and not summary.failures
    assert seen["difference"] > 0.02       # the main character changed, the reference did not
    assert stub.calls[-2] == PRESETS["Sad"]   # then the reference: the baseline's reading
    assert summary.latest is not None and summary.final is not None and summary.final.final
    assert summary.cycles == 1 and not summary.ended


def test_newer_requests_supersede_older_ones_and_nothing_queues(walk):
    stub = StubGenerator(walk, delay=0.4)
    engine_holder = {}
    requests: list[int] = []

    def on_tick(engine, info, now):
        engine_holder["engine"] = engine
        if engine.confirm_enabled and not requests:
            requests.append(engine.request_edit(PRESETS["Sad"]))
            time.sleep(0.05)  # the worker takes the first request
            requests.append(engine.request_edit(PRESETS["Happy"]))
            requests.append(engine.request_edit(PRESETS["Angry"]))

    applied = []
    original = LiveEngine._applied

    def record(self, request, *pace):
        applied.append(request.request)
        original(self, request, *pace)

    LiveEngine._applied = record
    try:
        # Six seconds: each request asks the slow stub for its target and its reference.
        run_headless(KinematicSource(WALK, walk), LiveConfig(), seconds=6.0,
                     on_tick=on_tick, generator_factory=lambda: stub)
    finally:
        LiveEngine._applied = original
    # Warm-up's call, the first request (running when the others came), the newest one;
    # each request asks for its target and then for the reference (the baseline's reading).
    assert stub.calls[1::2] == [PRESETS["Sad"], PRESETS["Angry"]]
    assert len(stub.calls) == 5
    assert applied == [requests[-1]]
    engine = engine_holder["engine"]
    assert engine.state().synthesis == "standby"
    assert not any(t.name.startswith("eemc-live") for t in threading.enumerate())


def test_a_clip_that_ends_finishes_gracefully_and_replays_an_edit(walk):
    clip = walk.replace(loop=False)
    stub = StubGenerator(walk)
    seen: dict = {}

    def on_tick(engine, info, now):
        state = engine.state()
        if state.animation == "finished" and "finished" not in seen:
            seen["finished"] = state
            engine.request_edit(PRESETS["Afraid"])
        if "finished" in seen and state.animation == "replaying":
            seen["replaying"] = state

    summary = run_headless(KinematicSource(WALK, clip), LiveConfig(),
                           seconds=clip.duration + 1.5, on_tick=on_tick,
                           generator_factory=lambda: stub)
    finished = seen["finished"]
    assert finished.prediction == "stopped" and finished.confirm_enabled
    assert seen["replaying"].prediction == "predicting"
    assert summary.edits == 1 and not summary.failures


def test_missing_generator_keeps_playing_and_says_so(walk, tmp_path):
    config = LiveConfig(generator_folder=str(tmp_path / "none"))
    summary = run_headless(KinematicSource(WALK, walk), config, seconds=2.5)
    assert any("motion synthesis unavailable" in failure for failure in summary.failures)
    assert summary.final is not None  # classification still ran (one pass: Algorithm 4.2)
    assert summary.edits == 0


def test_policy_character_is_edited_per_frame_without_falling():
    source = load_source(REPO / "data" / "policies" / "deepmimic_walk.json")
    stub = StubGenerator(source.reference)
    seen = {}

    def on_tick(engine, info, now):
        if engine.confirm_enabled and "edit" not in seen:
            seen["edit"] = engine.request_edit(PRESETS["Sad"])
        seen["falls"] = engine.num_falls + int(engine.fallen)
        seen["mode"] = engine.mode

    # Seven seconds: the per-frame synthesizer measures the rules' response before the
    # first edit (a few seconds on a busy machine).
    summary = run_headless(source, LiveConfig(show_reference=True), seconds=7.0,
                           on_tick=on_tick, generator_factory=lambda: stub)
    assert seen["mode"] == "physics" and "edit" in seen
    assert summary.edits == 1 and seen["falls"] == 0
    assert stub.calls[-2] == PRESETS["Sad"]   # then the reference: the baseline's reading


def test_spacetime_policy_plays_classifies_and_takes_an_edit():
    source = load_source(REPO / "data" / "policies" / "walk.json")
    assert isinstance(source, PolicySource) and source.run.policy_format == "spacetime_ppo"
    stub = StubGenerator(source.reference)
    seen = {"roots": []}

    def on_tick(engine, info, now):
        if engine.confirm_enabled and "edit" not in seen:
            # a quarter: what our Spacetime walk keeps of Sad's PD edit from any phase
            # (docs/app.md); at half, an edit that lands at an unlucky phase of the gait
            # (the worker's timing decides which) made it fall in one CI run
            seen["edit"] = engine.request_edit(PRESETS["Sad"], 0.25)
        seen["roots"].append(np.array(info.roots[0]))
        seen["mode"] = engine.mode
        seen["reference"] = engine.last_reference_pose

    # Seven seconds: the per-frame synthesizer measures the rules' response before the
    # first edit (a few seconds on a busy machine).
    summary = run_headless(source, LiveConfig(show_reference=True), seconds=7.0,
                           on_tick=on_tick, generator_factory=lambda: stub)
    assert seen["mode"] == "physics" and "edit" in seen
    assert summary.edits == 1 and not summary.failures
    assert stub.calls[-2] == PRESETS["Sad"]   # then the reference: the baseline's reading
    assert summary.latest is not None and summary.final is not None   # classified
    assert summary.playback_seconds == pytest.approx(7.0, abs=0.05)
    walked = seen["roots"][-1] - seen["roots"][0]
    assert walked[0] > 2.0                      # the green character walks along +X
    assert seen["reference"] is not None        # and the orange reference beside it


@pytest.mark.parametrize("run_file", ["walk.json", "deepmimic_walk.json"])
def test_a_preset_with_an_emotion_policy_switches_the_physics_character_to_it(run_file):
    """walk.json (our Spacetime policy) and deepmimic_walk.json (DeepMimic's) list a Tired
    policy: confirming Tired at full intensity hands the character to it at the next switch
    phase (no fall, the PD edit faded out, the reference follows), and "Reset to baseline"
    hands it back to the run's own policy."""
    from eemc.app.characters import SWITCH_PHASE

    source = load_source(REPO / "data" / "policies" / run_file)
    assert source.run.emotion_policy("Tired") is not None
    stub = StubGenerator(source.reference)
    seen = {"drivers": []}

    def on_tick(engine, info, now):
        character = engine.character
        if engine.confirm_enabled and "edit" not in seen:
            seen["edit"] = engine.request_edit(PRESETS["Tired"])
            seen["pace"] = engine.applied.tempo, engine.applied.stride
            seen["edit_time"] = character.elapsed
        elif "edit" in seen and character.emotion_policy == "Tired" and "switched" not in seen:
            seen["switched"] = character.elapsed
            seen["phase"] = character.character.phase
            seen["reference"] = character.reference.controller.motion is character.character.reference
        elif "switched" in seen and character.elapsed > seen["switched"] + 2.0 and "back" not in seen:
            engine.reset_to_baseline()
            seen["back"] = True
            seen["back_time"] = character.elapsed
        elif "back_time" in seen and character.emotion_policy is None and "returned" not in seen:
            seen["returned"] = character.elapsed
        seen["drivers"].append(character.emotion_policy)
        seen["falls"] = engine.num_falls + int(engine.fallen)

    summary = run_headless(source, LiveConfig(show_reference=True), seconds=11.0,
                           on_tick=on_tick, generator_factory=lambda: stub)
    assert "switched" in seen and seen["falls"] == 0 and not summary.failures
    assert seen["switched"] - seen["edit_time"] <= source.reference.duration + 0.1
    # the switch happens within a control step of the phase
    assert abs(seen["phase"] - SWITCH_PHASE) < 2.0 / (30 * source.reference.duration)
    assert seen["reference"]
    assert seen["pace"][0] < 1.0            # the tired reference's cycle is slower
    assert "returned" in seen and seen["drivers"][-1] is None
    assert seen["returned"] - seen["back_time"] <= 1.5     # a tired cycle at most


def test_an_emotion_policy_that_cannot_take_over_a_state_starts_from_its_reference(tmp_path,
                                                                                 monkeypatch):
    """An emotion policy's run file saying "takes_over_state": false (trained on another gait)
    is switched to from its own reference state where the character is, not by carrying the
    simulated state over."""
    import json

    from spacetime.character import SpacetimeCharacter

    tired = json.loads((REPO / "data" / "policies" / "walk_tired.json").read_text())
    (tmp_path / "walk_tired.json").write_text(json.dumps({**tired, "takes_over_state": False}))
    walk = json.loads((REPO / "data" / "policies" / "walk.json").read_text())
    walk["emotion_policies"] = {"Tired": "walk_tired.json"}
    (tmp_path / "walk.json").write_text(json.dumps(walk))
    switches = []
    original = SpacetimeCharacter.switch_policy

    def recorded(self, policy, fade_seconds=0.5, carry_state=True):
        switches.append((fade_seconds, carry_state))
        return original(self, policy, fade_seconds, carry_state)

    monkeypatch.setattr(SpacetimeCharacter, "switch_policy", recorded)
    source = load_source(tmp_path / "walk.json")
    stub = StubGenerator(source.reference)
    seen = {}

    def on_tick(engine, info, now):
        if engine.confirm_enabled and "edit" not in seen:
            seen["edit"] = engine.request_edit(PRESETS["Tired"])
        if engine.character.emotion_policy == "Tired":
            seen["switched"] = True
        seen["falls"] = engine.num_falls + int(engine.fallen)

    run_headless(source, LiveConfig(), seconds=6.0, on_tick=on_tick, generator_factory=lambda: stub)
    assert seen.get("switched") and seen["falls"] == 0
    assert switches[0] == (0.0, False)
