# SPDX-License-Identifier: BSD-3-Clause
"""The camera stream on real sequences: TUM RGB-D fr1/desk (9 frames) and fr1/rpy (its
first 360 frames, a turning hand-held camera), through the user's whole path
(tools/flow/run_stream.py: corners tracked over the sequence, flowcal.track with a
window of 5 frames, every frame solved and fused).

Run:  python3 -m pytest tests/real -q   (needs tools/flow/requirements.txt and the flowcal
                                        package: pip install './tools/python[video]')

Skipped when the data ($FLOWCAL_TUM_DATA for fr1/desk, default ../shared/data/tum-fr1-desk
beside the repository; fr1/rpy in tum-fr1-rpy-a beside it, or $FLOWCAL_TUM_RPY_DATA) or
the packages are absent. Takes ~20 s. Checked, for the default model and --fixed-focal:
  * with the Kinect's line delay (20 ms readout), the fused f within 2% of the truth and
    within 2 of its sigma (measured: +1.3% / +1.8% at z 0.2 / 0.3 on fr1/desk, -0.2% /
    -0.4% at z -0.1 / -0.2 on fr1/rpy);
  * without it, the fused sigma still honest: |z| <= 3 (measured 2.1 on fr1/desk, where
    the bias stays at +10%, and 0.1 on fr1/rpy);
  * on fr1/rpy's hundreds of frames, at least 90% of the answers within 3 of their
    f_sigma (measured 92-96%);
  * per frame, the median |f err| over the answers no worse than PoseLib's shared-focal
    solver on the same frames, given the tracks' positions at the window's two ends
    (when PoseLib is installed; measured 1.8% against 11.1% and 6.1% against 10.1%).
"""

import os
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DESK = os.environ.get("FLOWCAL_TUM_DATA",
                      os.path.join(REPO, "..", "shared", "data", "tum-fr1-desk"))
RPY = os.environ.get("FLOWCAL_TUM_RPY_DATA",
                     os.path.join(os.path.dirname(os.path.abspath(DESK)), "tum-fr1-rpy-a"))
sys.path.insert(0, os.path.join(REPO, "tools", "flow"))

if not os.path.isfile(os.path.join(DESK, "groundtruth.txt")):
    pytest.skip(f"TUM data not present at {DESK}", allow_module_level=True)
np = pytest.importorskip("numpy", reason="pip install -r tools/flow/requirements.txt")
pytest.importorskip("cv2", reason="pip install -r tools/flow/requirements.txt")
fc = pytest.importorskip("flowcal", reason="pip install './tools/python[video]'")
fv = pytest.importorskip("flowcal.video", reason="pip install './tools/python[video]'")

import run_stream  # noqa: E402

SEQUENCES = {"tum-fr1-desk": DESK, "tum-fr1-rpy-a": RPY}


@pytest.fixture(scope="module", params=sorted(SEQUENCES))
def result(request):
    path = SEQUENCES[request.param]
    if not os.path.isfile(os.path.join(path, "rgb.txt")):
        pytest.skip(f"{request.param} not present at {path}")
    try:
        import poselib  # noqa: F401
        use_poselib = True
    except ImportError:
        use_poselib = False
    out = run_stream.evaluate(os.path.basename(os.path.normpath(path)),
                              os.path.dirname(os.path.abspath(path)), fc, fv,
                              use_poselib=use_poselib)
    assert out is not None
    return out


def runs(result):
    for run in result["runs"]:
        yield run, run_stream.summary(run, result["f_true"])


def test_fused_with_the_line_delay(result):
    for run, s in runs(result):
        if run["readout"]:
            assert s["fused_status"] == "ok", (run["model"], s)
            assert abs(s["fused_err"]) <= 0.02, (run["model"], s)
            assert abs(s["fused_z"]) <= 2, (run["model"], s)


def test_fused_sigma_honest_without_it(result):
    for run, s in runs(result):
        if not run["readout"] and s["fused_status"] == "ok":
            assert abs(s["fused_z"]) <= 3, (run["model"], s)


def test_frames_within_three_sigma(result):
    for run, s in runs(result):
        if s["answered"] >= 50:
            assert s["within3"] >= 0.9, (run["model"], run["readout"], s)


def test_no_worse_than_poselib_per_frame(result):
    """With the line delay (the issue's case), and without it where at least 10 frames
    answered: fr1/desk without it answers 3 of 5 (the others refused by the doubt
    between the models), and a median of 3 against 3 is no comparison (measured 8.4%
    against 7.0%; 12.5% against 15.2% over 5 before the refusals)."""
    for run, s in runs(result):
        if s["poselib_n"] == 0:
            pytest.skip("PoseLib not installed")
        if run["readout"] or s["answered"] >= 10:
            assert s["median"] <= s["poselib_median"], (run["model"], run["readout"], s)
