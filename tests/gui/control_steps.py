"""The driver's steps for the controls of issue 20 (a test hook, not a test): the PAD view and
a real click on its plane, the method selector, compare, the reference toggle, saving the
edit, Reset to baseline, pause (a real space key), opening a bad and a good file, a
screenshot.  Mixed into :class:`app_driver.Scenario`; every observation goes to its
result file, which ``test_app_xvfb.py`` checks.
"""
from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
GOOD_FILE = REPO / "tests" / "fixtures" / "bandai" / "dataset-1_walk_sad_001.bvh"
PLANE_POINT = (0.5, -0.5)
"""Where the test clicks the PAD plane (Pleasure, Arousal)."""
SHORTCUTS = ("<space>", "<Return>", "<Control-o>", "<Control-s>", "<Control-q>")


def _motion_difference(saved, shown) -> dict:
    """How a saved motion compares with the one shown (frames, duration, largest changes)."""
    same_frames = saved.num_frames == shown.num_frames
    return {"frames": [saved.num_frames, shown.num_frames],
            "duration": [saved.duration, shown.duration],
            "root_m": float(np.abs(saved.root_positions - shown.root_positions).max())
            if same_frames else None,
            "hinge_rad": float(np.abs(saved.hinge_angles - shown.hinge_angles).max())
            if same_frames else None}


class ControlSteps:
    """Steps after the first edit; each returns the next step, or None to be called again."""

    def waited_since(self, mark: str) -> float:
        return time.perf_counter() - self.marks[mark]

    def mark(self, name: str) -> None:
        self.marks[name] = time.perf_counter()

    # ----------------------------------------------------------- PAD view
    def click_plane(self):
        window = self.app.window
        if window.pad_view_pending:
            return None
        self.note(shortcuts={key: bool(self.app.root.bind(key)) for key in SHORTCUTS},
                  pad_view_redraw_ms=[1000 * s for s in window.pad_view.redraw_seconds])
        self.note(plane_before=window.slider_pad())
        self._click_plane()
        self.plane_clicks = 1
        return self.wait_for_plane

    def _click_plane(self) -> None:
        x, y = self.app.window.pad_view.screen_point(*PLANE_POINT)
        subprocess.Popen(["xdotool", "mousemove", "--sync", str(x), str(y), "click", "1"])
        self.mark("plane")

    def wait_for_plane(self):
        pad = self.app.window.slider_pad()
        hit = np.allclose(pad[:2], PLANE_POINT, atol=0.03)
        if not hit and self.plane_clicks < 3 and self.waited_since("plane") > 4:
            # on a machine this busy an X click can be lost (the pointer moved while Tk was
            # busy); a person would click again, and so does the test, at most three times
            self._click_plane()
            self.plane_clicks += 1
            return None
        if not hit and self.waited_since("plane") < 10:
            return None
        self.note(plane_click={"worked": bool(hit), "sliders": pad})
        return self.switch_method

    # ------------------------------------------------------------- method
    def switch_method(self):
        from gui.control_window import METHOD_LABELS

        box = self.app.window.method_box
        box.set(METHOD_LABELS["direct"])
        box.event_generate("<<ComboboxSelected>>")
        self.note(method_switch={"state_after": self.state_line()})
        self.mark("method")
        return self.wait_for_method

    def wait_for_method(self):
        applied = self.app.engine.applied
        if (applied is None or applied.method != "direct") and self.waited_since("method") < 90:
            return None
        self.results["method_switch"].update(
            applied_method=None if applied is None else applied.method,
            applied_pad=None if applied is None else list(applied.pad),
            edit_label=self.app.window.edit_label.cget("text"), state_line=self.state_line())
        return self.compare

    # ------------------------------------------------ compare and reference
    def compare(self):
        window, engine = self.app.window, self.app.engine
        character = engine.character
        window.compare_button.invoke()
        on = {"state_line": self.state_line(), "comparing": engine.comparing,
              "shows_baseline": character.current is character.baseline}
        window.compare_button.invoke()
        off = {"state_line": self.state_line(), "comparing": engine.comparing,
               "shows_edit": character.current is engine.edit_result.motion}
        self.note(compare={"on": on, "off": off})
        window.reference_button.invoke()
        self.note(reference={"hidden": {"state_line": self.state_line(),
                                        "shown": engine.reference_shown}})
        self.mark("reference")
        return self.reference_back

    def reference_back(self):
        if self.app.tick_times[-1] < self.marks["reference"]:
            return None
        engine = self.app.engine
        self.results["reference"]["hidden"]["pose"] = engine.last_reference_pose is not None
        self.app.window.reference_button.invoke()
        self.results["reference"]["back"] = {"state_line": self.state_line(),
                                             "shown": engine.reference_shown}
        return self.save_json

    # -------------------------------------------------------------- saving
    def save_json(self):
        folder = self.result_path.parent
        self.app.save_edit(folder / "missing" / "edit.json")       # a folder that is not there
        self.note(save_refused=self.app.window.message_label.cget("text"))
        self.save_targets = [folder / "edited.json", folder / "edited.bvh"]
        self.saved = {}
        return self.save_next

    def save_next(self):
        from eemc.app.messages import EditSaved

        message = self.app.last_messages.get(EditSaved)
        if message is not None:
            self.saved[message.path] = message.record
        waiting = self.marks.get("saving_path")
        if waiting is not None and str(waiting) not in self.saved:
            return None if self.waited_since("saving") < 60 else self.check_saved
        pending = [path for path in self.save_targets if str(path) not in self.saved]
        if not pending:
            return self.check_saved
        self.app.save_edit(pending[0])
        self.marks["saving_path"] = pending[0]
        self.mark("saving")
        return None

    def check_saved(self):
        from eemc.bvh import read_bvh
        from eemc.motion import load_motion

        shown = self.app.engine.edit_result.motion
        json_path, bvh_path = (str(path) for path in self.save_targets)
        if json_path not in self.saved or bvh_path not in self.saved:
            self.note(saved={"message": self.app.window.message_label.cget("text"),
                             "written": sorted(self.saved)})
            return self.reset
        record = json.loads(Path(self.saved[json_path]).read_text())
        self.note(saved={"message": self.app.window.message_label.cget("text"),
                         "json": _motion_difference(load_motion(json_path), shown),
                         "record": {key: record.get(key) for key in
                                    ("method", "target_pad", "intensity", "tempo",
                                     "predicted_pad", "input", "output")},
                         "bvh_frames": read_bvh(bvh_path).num_frames,
                         "bvh_record": Path(self.saved[bvh_path]).is_file()})
        return self.reset

    # --------------------------------------------------------------- reset
    def reset(self):
        window, engine = self.app.window, self.app.engine
        window.reset_button.invoke()
        self.note(reset={"state_line": self.state_line(), "applied": engine.applied is not None,
                         "edit_label": window.edit_label.cget("text"),
                         "target": self.app.window.pad_contents.target,
                         "shows_baseline": engine.character.current is engine.character.baseline})
        return self.pause

    # --------------------------------------------------------------- pause
    def press_space(self) -> None:
        window = self.results["windows"]["control"][0]
        subprocess.run(["xdotool", "windowfocus", "--sync", window], timeout=20)
        subprocess.run(["xdotool", "key", "--window", window, "space"], timeout=20)

    def pause(self):
        self.press_space()
        self.mark("pause")
        return self.wait_for_pause

    def wait_for_pause(self):
        if not self.app.engine.paused:
            if self.waited_since("pause") < 10:
                return None
            self.note(pause={"worked": False, "state_line": self.state_line()})
            return self.open_bad
        if "paused_at" not in self.marks:
            self.marks["paused_at"] = self.app.engine.playback_seconds
            self.mark("pause_seen")
            return None
        if self.waited_since("pause_seen") < 0.6:
            return None
        self.note(pause={"worked": True, "state_line": self.state_line(),
                         "held_seconds": self.app.engine.playback_seconds
                         - self.marks["paused_at"]})
        self.press_space()
        self.mark("resume")
        return self.wait_for_resume

    def wait_for_resume(self):
        if self.app.engine.paused and self.waited_since("resume") < 10:
            return None
        self.results["pause"]["resumed_state"] = self.state_line()
        return self.open_bad

    # ------------------------------------------------------------- opening
    def open_bad(self):
        bad = self.result_path.parent / "broken.json"
        bad.write_text("{not json")
        self.engine_before = self.app.engine
        self.app.open_source(bad)
        self.mark("open")
        return self.wait_for_bad

    def wait_for_bad(self):
        from eemc.app.messages import SourceFailed

        if SourceFailed not in self.app.last_messages and self.waited_since("open") < 60:
            return None
        self.note(open_bad={"message": self.app.window.message_label.cget("text"),
                            "same_engine": self.app.engine is self.engine_before,
                            "playing": self.app.engine.playback_seconds,
                            "state_line": self.state_line()})
        self.app.open_source(GOOD_FILE)
        self.mark("open")
        return self.wait_for_good

    def wait_for_good(self):
        engine = self.app.engine
        switched = engine is not self.engine_before
        if not (switched and engine.ready) and self.waited_since("open") < 120:
            return None
        self.note(open_good={"switched": switched, "ready": engine.ready,
                             "title": self.app.root.title(),
                             "models_reused": engine.models is self.engine_before.models,
                             "source": str(engine.source.path), "state_line": self.state_line(),
                             "message": self.app.window.message_label.cget("text"),
                             "old_closed": self.engine_before.closed,
                             "played": engine.playback_seconds,
                             "duration": engine.character.duration})
        path = self.result_path.parent / "screenshot_action.png"
        self.app.save_screenshot(path)
        self.note(screenshot_action={"exists": path.is_file(),
                                     "message": self.app.window.message_label.cget("text")})
        return self.finish
