"""flowcal on real frames: TUM RGB-D fr1/desk (9 frames in ../shared/data/tum-fr1-desk).

Run:  python3 -m pytest tests/real -q        (needs tools/flow/requirements.txt installed)

Skipped when the data folder ($FLOWCAL_TUM_DATA, default ../shared/data/tum-fr1-desk
beside the repository) is absent, or when OpenCV / numpy are not installed. The flowcal
binary is $FLOWCAL_BIN, else it is built from this tree with CMake into
/tmp/flowcal-tum-build ($FLOWCAL_TUM_BUILD). Takes ~5 s (plus ~10 s for a fresh build).

The pipeline (tools/flow/run_tum.evaluate) runs twice: on the plain flow ("plain") and on
the flow referred to the mid-row instant of a 20 ms rolling shutter ("rs"), each solved
with the library's defaults ("default", robust) and with --no-robust. Checked, for every
frame k and step s (s = 1, 2, 3 where possible):
  * the ground truth's conventions: the flow predicted from the true motion and the
    Kinect depth matches the tracked flow, and flipping the sign of omega or v does not;
  * every solve reports a known status, estimates exactly when it is ok, exit code 0
    exactly for ok (frames the library cannot handle are reported, not answered);
  * per frame, for the deterministic plain fit (--no-robust, both flows): the errors
    against the truth stay within the bounds recorded from the measured run of
    2026-12-13 with a margin: |f err| <= max(1.5 e, e + 0.05), omega err <=
    max(1.5 e, e + 0.10), v angle <= max(1.5 e, e + 10 deg); a frame that was ok must
    stay ok;
  * in aggregate, for all four: frames ok and median |f err| not worse than recorded
    (with DEFAULT_SLACK_* for the robust default, whose per-frame answers move with the
    seed and with every change to LMedS: docs/tum_results.md, D4);
  * the issue-6 acceptance, median |f err| <= 10%, on the RS-corrected plain fit.
Re-record after a deliberate change: FLOWCAL_TUM_RECORD=1 python3 -m pytest tests/real -q -s
prints the new tables.
"""

import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.environ.get("FLOWCAL_TUM_DATA",
                      os.path.join(REPO, "..", "shared", "data", "tum-fr1-desk"))
sys.path.insert(0, os.path.join(REPO, "tools", "flow"))

if not os.path.isfile(os.path.join(DATA, "groundtruth.txt")):
    pytest.skip(f"TUM data not present at {DATA}", allow_module_level=True)
np = pytest.importorskip("numpy", reason="pip install -r tools/flow/requirements.txt")
pytest.importorskip("cv2", reason="pip install -r tools/flow/requirements.txt")

import run_tum  # noqa: E402

STATUSES = {"ok", "bad_arg", "workspace_too_small", "too_few_points", "nonfinite",
            "degenerate_data", "no_translation", "no_forward_motion", "no_lateral_motion",
            "degenerate_rotation", "no_real_focal", "no_convergence", "too_few_inliers",
            "no_depth", "no_consensus", "focal_undetermined"}

# Measured 2026-12-13 (opencv-python-headless 5.1.0.95, flowcal ddbe8c0):
# (k, s) -> None (the library reported a failure) or (f_rel, omega_rel, v_deg), errors
# against the +-5 ms truth at t - 10 ms; f_rel signed. Per-frame bounds are checked for the
# plain fit (--no-robust), which is deterministic; the robust default changes frame by
# frame with the seed and with any change to LMedS (docs/tum_results.md, D4), so it gets
# aggregate bounds only.
RECORDED = {
    ("plain", "no-robust"): {
        (1, 1): (0.437, 0.38, 153), (2, 1): (0.258, 0.41, 7), (3, 1): (0.322, 0.16, 16),
        (4, 1): (-0.020, 0.21, 171), (5, 1): (0.071, 0.22, 9), (6, 1): (0.191, 0.42, 12),
        (7, 1): (-0.465, 0.26, 138), (2, 2): (0.237, 0.42, 15), (3, 2): (0.192, 0.18, 11),
        (4, 2): (0.137, 0.18, 6), (5, 2): (-0.038, 0.24, 5), (6, 2): (-0.343, 0.43, 126),
        (3, 3): (0.099, 0.20, 13), (4, 3): (0.066, 0.23, 11), (5, 3): (-0.072, 0.23, 4),
    },
    # flow referred to the mid-row instant, rolling-shutter readout 20 ms
    ("rs", "no-robust"): {
        (1, 1): (-0.015, 0.07, 18), (2, 1): (0.604, 0.57, 22), (3, 1): (0.066, 0.09, 6),
        (4, 1): (-0.047, 0.29, 10), (5, 1): (0.450, 0.18, 12), (6, 1): (-0.549, 0.49, 135),
        (7, 1): (-0.305, 0.45, 145), (2, 2): (-0.026, 0.40, 10), (3, 2): (0.038, 0.19, 10),
        (4, 2): (0.014, 0.25, 4), (5, 2): (0.021, 0.04, 6), (6, 2): (-0.308, 0.44, 131),
        (3, 3): (-0.025, 0.19, 11), (4, 3): (0.032, 0.41, 11), (5, 3): (-0.009, 0.05, 6),
    },
}
# aggregate records: (frames ok, median |f err| over the ok frames)
RECORDED_SUMMARY = {
    ("plain", "default"): (13, 0.255),
    ("plain", "no-robust"): (15, 0.191),
    ("rs", "default"): (6, 0.493),
    ("rs", "no-robust"): (15, 0.038),
}
# the robust default: how far the aggregate may move before the test calls it a regression
DEFAULT_SLACK_OK = 4        # frames
DEFAULT_SLACK_MEDIAN = 0.25
RS_READOUT = run_tum.RS_READOUT
ACCEPT_MEDIAN_F = 0.10      # issue 6 acceptance, met by the RS-corrected plain fit


def _evaluate(work, rs):
    configs = {c: run_tum.CONFIGS[c] for c in ("default", "no-robust")}
    return run_tum.evaluate(DATA, run_tum.DEFAULT_CALIB, None, work, run_tum.STEPS,
                            configs=configs, progress=False, rs_readout=rs)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {"plain": _evaluate(str(tmp_path_factory.mktemp("plain")), 0.0)}
    out["rs"] = _evaluate(str(tmp_path_factory.mktemp("rs")), RS_READOUT)
    if os.environ.get("FLOWCAL_TUM_RECORD"):
        for tag, r in out.items():
            for c in r["configs"]:
                print(f"\n({tag!r}, {c!r}): {{")
                for row in r["rows"]:
                    o = row["solves"][c]
                    e = o["err"]
                    v = None if o["status"] != "ok" else \
                        (round(e["f_rel"], 3), round(e["omega_rel"], 2), round(e["v_deg"]))
                    print(f"    ({row['k']}, {row['s']}): {v},")
                sm = run_tum.summary(r, c)["all"]
                print(f"}}  summary: ({sm['ok']}, {sm['median_abs_f_rel']})")
    return out


@pytest.fixture(scope="module")
def res(runs):
    return runs["plain"]


def test_frames_and_steps(res):
    got = {(r["k"], r["s"]) for r in res["rows"]}
    assert got == set(RECORDED[("plain", "no-robust")]), sorted(got)
    for r in res["rows"]:
        assert r["n"] >= 100, f"frame {r['k']} s={r['s']}: only {r['n']} tracked corners"


def test_truth_conventions(res):
    """The truth (omega, v, f) with the Kinect depth predicts the measured flow."""
    for r in res["rows"]:
        c = r["check"]
        where = f"k={r['k']} s={r['s']}"
        assert c["n_depth"] >= 100, where
        assert c["flow_err_px_frame_win"] < 1.0, (where, c)
        assert c["flow_err_px_frame_5ms"] < 4.0, (where, c)
        assert c["proj_err_px"] < 2.5, (where, c)
        # a sign error would show: the flipped conventions are far worse
        assert c["flow_err_px_frame_neg_omega"] > 10.0, (where, c)
        assert c["flow_err_px_frame_neg_v"] > 3.0, (where, c)


@pytest.mark.parametrize("tag", ["plain", "rs"])
@pytest.mark.parametrize("config", ["default", "no-robust"])
def test_status_reported(runs, tag, config):
    """Every frame gets a status; estimates exactly when it is ok; exit 0 exactly for ok
    (run_tum.solve raises when the exit code and the status disagree)."""
    for r in runs[tag]["rows"]:
        o = r["solves"][config]
        assert o["status"] in STATUSES, o
        if o["status"] == "ok":
            assert all(o[k] is not None for k in ("f", "fdot", "omega", "v_dir")), o
            assert np.isfinite(o["f"]) and o["f"] > 0
            assert o["n_inliers"] >= 8
        else:
            assert o["f"] is None and o["omega"] is None and o["v_dir"] is None, o
    failed = [r for r in runs[tag]["rows"] if r["solves"][config]["status"] != "ok"]
    for r in failed[:1] + runs[tag]["rows"][:1]:
        o = r["solves"][config]
        p = subprocess.run(o["cmd"].split(), capture_output=True, text=True)
        assert (p.returncode == 0) == (o["status"] == "ok"), (p.returncode, o["status"])


def _bound(e, add, cap=None):
    b = max(1.5 * abs(e), abs(e) + add)
    return min(b, cap) if cap else b


@pytest.mark.parametrize("key", sorted(RECORDED), ids="-".join)
def test_errors_within_recorded_bounds(runs, key):
    tag, config = key
    bad = []
    for r in runs[tag]["rows"]:
        fk = (r["k"], r["s"])
        o = r["solves"][config]
        rec = RECORDED[key][fk]
        if o["status"] != "ok":
            if rec is not None:
                bad.append(f"{fk}: was ok, now {o['status']}")
            continue
        e = o["err"]
        if rec is None:
            bf, bo, bv = UNRECORDED
        else:
            bf = _bound(rec[0], 0.05)
            bo = _bound(rec[1], 0.10)
            bv = _bound(rec[2], 10.0, 180.0)
        if abs(e["f_rel"]) > bf:
            bad.append(f"{fk}: |f err| {abs(e['f_rel']):.3f} > {bf:.3f} (f = {o['f']:.1f})")
        if e["omega_rel"] > bo:
            bad.append(f"{fk}: omega err {e['omega_rel']:.2f} > {bo:.2f}")
        if e["v_deg"] > bv + 1e-9:
            bad.append(f"{fk}: v angle {e['v_deg']:.0f} > {bv:.0f} deg")
    assert not bad, f"{tag}/{config}:\n" + "\n".join(bad)


@pytest.mark.parametrize("key", sorted(RECORDED_SUMMARY), ids="-".join)
def test_summary_not_worse(runs, key):
    tag, config = key
    sm = run_tum.summary(runs[tag], config)["all"]
    ok, med = RECORDED_SUMMARY[key]
    slack_ok, slack_med = (DEFAULT_SLACK_OK, DEFAULT_SLACK_MEDIAN) if config == "default" \
        else (0, 0.05)
    assert sm["ok"] >= ok - slack_ok, f"{tag}/{config}: {sm['ok']} ok, recorded {ok}"
    if sm["ok"]:
        assert sm["median_abs_f_rel"] <= med + slack_med, (tag, config, sm)


def test_acceptance_median_focal(runs):
    """Issue 6: median focal error <= 10% where the library reports success, met by the
    plain fit on rolling-shutter-corrected flow (the default robust path does not meet it;
    see docs/tum_results.md)."""
    sm = run_tum.summary(runs["rs"], "no-robust")["all"]
    assert sm["ok"] == sm["frames"]
    assert sm["median_abs_f_rel"] <= ACCEPT_MEDIAN_F, sm
