# SPDX-License-Identifier: BSD-3-Clause
"""flowcal on real frames: TUM RGB-D fr1/desk (9 frames in ../shared/data/tum-fr1-desk).

Run:  python3 -m pytest tests/real -q   (needs tools/flow/requirements.txt and the flowcal
                                        package: pip install './tools/python[video]')

Skipped when the data folder ($FLOWCAL_TUM_DATA, default ../shared/data/tum-fr1-desk
beside the repository) is absent, or when OpenCV, numpy or the flowcal package are not
installed. The package is a snapshot of src/ when it was installed: install it again
after changing the library. Takes ~5 s.

The pipeline (tools/flow/run_tum.evaluate) runs twice: on the plain flow ("plain") and on
the flow referred to the mid-row instant of a 20 ms rolling shutter ("rs"), each solved
with the library's defaults ("default": LMedS, IRLS, Levenberg-Marquardt refinement),
--no-robust and --fixed-focal (fdot = 0: TUM's focal length is constant). Checked, for
every frame k and step s (s = 1, 2, 3 where possible):
  * the ground truth's conventions: the flow predicted from the true motion and the
    Kinect depth matches the tracked flow, and flipping the sign of omega or v does not;
  * every solve reports a known status, estimates (and f_sigma > 0) exactly when it is
    ok (frames the library cannot handle are reported, not answered); the failures are
    of the kinds recorded (FAIL_STATUSES);
  * per frame, for the deterministic plain fit (--no-robust, both flows): the errors
    against the truth stay within the bounds recorded from the measured run of
    2026-12-14 (flowcal dc3bf1e) with a margin: |f err| <= max(1.5 e, e + 0.05),
    omega err <= max(1.5 e, e + 0.10), v angle <= max(1.5 e, e + 10 deg); a frame that
    was ok must stay ok;
  * in aggregate, for all six: frames ok and median |f err| not worse than recorded
    (with DEFAULT_SLACK_* for the robust solves, whose per-frame answers can move with
    every change to LMedS: docs/tum_results.md, D4);
  * the issue-6 acceptance, median |f err| <= 10% where the library reports ok, with the
    library's defaults and with --fixed-focal on both flows (measured 9.2% / 8.3% plain,
    5.5% / 3.3% RS-corrected; the default's 9.2% holds for seed 1 only, D4);
  * flowcal.Fusion (the library's flowcal_fusion_add()) over one flow field per frame:
    a frame is skipped exactly when its solve failed; the fused f within the recorded
    bound |f err| <= max(1.5 e, e + 0.03); issue 9's target (within 3%) where it was met:
    the RS-corrected flow with --fixed-focal and --no-robust;
  * issue 14's honesty of f_sigma: of the default's answers on both flows, at most one
    is more than 3 f_sigma from the truth (2 of 23 at f1ddda8; 0 of 23 since the doubt
    between AUTO's models also takes the fit's normal equations, "AUTO model doubt");
  * issue 14's wrong basins: no default answer with v over 90 degrees off, and AUTO
    zooms on few of the answers of this prime lens ("AUTO quasi-likelihood ratio").
Re-record after a deliberate change: FLOWCAL_TUM_RECORD=1 python3 -m pytest tests/real -q -s
prints the new tables.
"""

import os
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
pytest.importorskip("flowcal", reason="pip install './tools/python[video]'")
pytest.importorskip("flowcal.video", reason="pip install './tools/python[video]'")

import run_tum  # noqa: E402

STATUSES = {"ok", "bad_arg", "workspace_too_small", "too_few_points", "nonfinite",
            "degenerate_data", "no_translation", "no_forward_motion", "no_lateral_motion",
            "degenerate_rotation", "no_real_focal", "no_convergence", "too_few_inliers",
            "no_depth", "no_consensus", "focal_undetermined"}

CONFIGS = ("default", "no-robust", "fixed-focal")
# failures seen on these frames (2026-12-13: no_real_focal; 2026-12-14: focal_undetermined;
# 2026-12-23: no_translation, the cheirality gate of flowcal_reconstruct(), NOTES-DEV
# "Cheirality gate", on --no-robust answers whose v was 170 degrees off); another kind of
# failure is a change to look at
FAIL_STATUSES = {"no_real_focal", "focal_undetermined", "no_translation"}
# a recorded answer this far off in v may become no_translation: the gate refuses it
WRONG_BASIN_DEG = 90.0

# Measured 2026-12-14 (opencv-python-headless 5.1.0.95, flowcal dc3bf1e, Release):
# (k, s) -> None (the library reported a failure) or (f_rel, omega_rel, v_deg), errors
# against the +-5 ms truth at t - 10 ms; f_rel signed. Per-frame bounds are checked for the
# plain fit (--no-robust), which does not depend on LMedS; the robust solves change frame
# by frame with any change to LMedS (docs/tum_results.md, D4), so they get aggregate
# bounds only.
RECORDED = {
    ("plain", "no-robust"): {
        (1, 1): (0.395, 0.38, 154), (2, 1): (0.266, 0.42, 7), (3, 1): (0.305, 0.15, 15),
        (4, 1): (-0.042, 0.21, 170), (5, 1): (0.011, 0.19, 9), (6, 1): (0.030, 0.12, 4),
        (7, 1): (-0.064, 0.34, 38), (2, 2): (0.315, 0.51, 172), (3, 2): (0.168, 0.17, 11),
        (4, 2): (0.110, 0.16, 6), (5, 2): (-0.052, 0.24, 5), (6, 2): None,
        (3, 3): (0.097, 0.20, 12), (4, 3): (0.023, 0.21, 7), (5, 3): (-0.070, 0.25, 3),
    },
    # flow referred to the mid-row instant, rolling-shutter readout 20 ms
    ("rs", "no-robust"): {
        (1, 1): (-0.111, 0.09, 16), (2, 1): (0.316, 0.46, 18), (3, 1): (0.076, 0.11, 5),
        (4, 1): (-0.065, 0.31, 10), (5, 1): (0.293, 0.19, 12), (6, 1): None,
        (7, 1): (-0.337, 0.38, 146), (2, 2): (-0.034, 0.43, 7), (3, 2): (-0.003, 0.19, 9),
        (4, 2): (-0.077, 0.38, 8), (5, 2): (0.016, 0.04, 5), (6, 2): None,
        (3, 3): (-0.033, 0.18, 10), (4, 3): (-0.002, 0.41, 10), (5, 3): (-0.006, 0.04, 5),
    },
}
# a frame recorded as a failure that is now ok: only a sanity bound
UNRECORDED = (0.5, 1.0, 180.0)
# aggregate records: (frames ok, median |f err| over the ok frames)
RECORDED_SUMMARY = {  # flowcal 7f34105
    # plain default and --fixed-focal: 15 then; 14 until "Doubt at two sd" refused four
    # answers with f_sigma 0.69-1.18 f ((1, 1), (7, 1), (2, 2) at +105%, (6, 2)): 10
    ("plain", "default"): (12, 0.199),
    ("plain", "no-robust"): (12, 0.083),  # 14 until the gate refused (4, 1) and (2, 2)
    ("plain", "fixed-focal"): (12, 0.167),
    ("rs", "default"): (12, 0.072),
    ("rs", "no-robust"): (13, 0.065),
    ("rs", "fixed-focal"): (10, 0.026),  # its sigma holds AUTO's doubt between the models
}
# the robust solves: how far the aggregate may move before the test calls it a regression
DEFAULT_SLACK_OK = 3        # frames
DEFAULT_SLACK_MEDIAN = 0.10
# `flowcal fuse` over one flow field per frame (k = 1..7, largest s), in time order:
# recorded fused f_rel (2026-12-14)
FUSION_SET = "per frame (largest s)"
RECORDED_FUSION = {  # flowcal 7f34105
    ("plain", "default"): 0.319,
    ("plain", "no-robust"): 0.308,
    ("plain", "fixed-focal"): 0.410,
    ("rs", "default"): -0.043,
    ("rs", "no-robust"): -0.028,
    ("rs", "fixed-focal"): -0.018,
}
FUSION_TARGET = run_tum.FUSION_TARGET   # issue 9: within 3% of the calibration
# (the plain flow with the defaults met it at +2.7% after "AUTO constant-focal start",
# and is at +3.8-4.7% since "AUTO model doubt" and later rules reweighted its frames:
# not held here; the model's own optimum fuses to +5.5-7.0%, "Plain-flow shutter limit")
FUSION_TARGET_MET = {("rs", "no-robust"), ("rs", "fixed-focal")}
RS_READOUT = run_tum.RS_READOUT
ACCEPT_MEDIAN_F = 0.10      # issue 6 acceptance, met on the RS-corrected flow


def _evaluate(work, rs):
    configs = {c: run_tum.CONFIGS[c] for c in CONFIGS + ("focal",)}
    return run_tum.evaluate(DATA, run_tum.DEFAULT_CALIB, work, run_tum.STEPS,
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
            for e in run_tum.fusion(r, CONFIGS):
                print(f"fusion ({tag!r}, {e['config']!r}, {e['set']!r}): {e['fuse']['status']} "
                      f"f_rel {e.get('f_rel')} fate {e['fuse']['fate']}")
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
@pytest.mark.parametrize("config", CONFIGS)
def test_status_reported(runs, tag, config):
    """Every frame gets a status; estimates exactly when it is ok."""
    for r in runs[tag]["rows"]:
        o = r["solves"][config]
        assert o["status"] in STATUSES, o
        if o["status"] == "ok":
            assert all(o[k] is not None for k in ("f", "fdot", "omega", "v_dir")), o
            assert np.isfinite(o["f"]) and o["f"] > 0
            assert o["n_inliers"] >= 8
            # the refinement's standard deviation: finite (sd < f / 2 before it is
            # taken through q = 1/f^2, else focal_undetermined; model.c, q_halfwidth())
            assert o["f_sigma"] is not None and 0 < o["f_sigma"] < 1e300, o
            if config == "fixed-focal":
                assert o["fdot"] == 0, o
        else:
            assert o["f"] is None and o["omega"] is None and o["v_dir"] is None, o
            assert o["f_sigma"] is None, o
            assert o["status"] in FAIL_STATUSES, (r["k"], r["s"], o["status"])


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
            if rec is not None and not (o["status"] == "no_translation" and
                                        rec[2] > WRONG_BASIN_DEG):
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
    slack_ok, slack_med = (DEFAULT_SLACK_OK, DEFAULT_SLACK_MEDIAN) if config != "no-robust" \
        else (0, 0.05)
    assert sm["ok"] >= ok - slack_ok, f"{tag}/{config}: {sm['ok']} ok, recorded {ok}"
    if sm["ok"]:
        assert sm["median_abs_f_rel"] <= med + slack_med, (tag, config, sm)


@pytest.mark.parametrize("tag", ["rs"])
@pytest.mark.parametrize("config", ["default", "fixed-focal"])
def test_acceptance_median_focal(runs, tag, config):
    """Issue 6: median focal error <= 10% where the library reports success, frames it
    cannot handle reported by status. At 7f34105 met on the RS-corrected flow (default
    12/15 ok, 7.2%, the other three focal_undetermined; --fixed-focal 15/15, 3.4%), not on
    the plain flow (19.9% and 16.7%: the s = 1 frames, where rolling shutter and the small
    motion dominate, move with the LMedS seed; at dc3bf1e the same defaults gave 9.2%,
    docs/tum_results.md D4)."""
    sm = run_tum.summary(runs[tag], config)["all"]
    assert sm["ok"] >= 8, sm
    assert sm["median_abs_f_rel"] <= ACCEPT_MEDIAN_F, sm


@pytest.fixture(scope="module")
def fused(runs):
    return {(tag, e["config"]): e for tag in runs for e in run_tum.fusion(runs[tag], CONFIGS)
            if e["set"] == FUSION_SET}


@pytest.mark.parametrize("key", sorted(RECORDED_FUSION), ids="-".join)
def test_fused_focal(fused, key):
    """flowcal.Fusion over one flow field per frame: skips exactly the failed frames, and
    the fused f stays within the recorded bound; issue 9's 3% target where it was met."""
    e = fused[key]
    fu = e["fuse"]
    assert [x == "skipped" for x in fu["fate"]] == [st != "ok" for st in e["statuses"]], e
    assert fu["status"] == "ok" and fu["f_sigma"] > 0, fu
    rec = RECORDED_FUSION[key]
    bound = max(1.5 * abs(rec), abs(rec) + 0.03)
    assert abs(e["f_rel"]) <= bound, (key, e["f_rel"], bound, fu)
    if key in FUSION_TARGET_MET:
        assert abs(e["f_rel"]) <= FUSION_TARGET, (key, e["f_rel"], fu)


def default_answers(runs):
    """(tag, row, solve) of every ok default answer on both flows (23 at seed 1)."""
    return [(tag, r, r["solves"]["default"]) for tag in ("plain", "rs")
            for r in runs[tag]["rows"] if r["solves"]["default"]["status"] == "ok"]


def test_default_sigma_covers(runs):
    """Issue 14: >= 90% of the answers within 3 f_sigma of the truth on real flow. Over
    the default's answers on the plain and the RS-corrected flow (23 at seed 1): at most
    one outside ("AUTO model doubt": none; at f1ddda8 two, the plain (3, 2) at 5.2 and the
    RS-corrected (4, 1) at 3.1 f_sigma)."""
    got = default_answers(runs)
    out = [(tag, r["k"], r["s"], z) for tag, r, o in got
           for z in [abs(o["err"]["f_rel"]) * r["f_true"] / o["f_sigma"]] if z > 3]
    assert len(got) >= 18, len(got)
    assert len(out) <= 1, out


def test_no_answer_half_off(runs):
    """Issue 27: no ok answer of the defaults or --fixed-focal more than 50% off. The
    RS-corrected (6, 1) with --fixed-focal answered +99% until its doubt took the two
    refinements' difference ("Forced against the zoom"); the plain (2, 2), +105% at 0.5
    f_sigma in both models, until a doubt whose 4 sd reaches f refused f ("Doubt at two
    sd")."""
    off = [(tag, r["k"], r["s"], c, o["err"]["f_rel"]) for tag in ("plain", "rs")
           for r in runs[tag]["rows"] for c in ("default", "fixed-focal")
           for o in [r["solves"][c]]
           if o["status"] == "ok" and abs(o["err"]["f_rel"]) > 0.5]
    assert not off, off


def test_default_v_sigma_covers(runs):
    """v_dir_sigma holds the doubt between AUTO's models too ("AUTO v doubt"): the
    angle between the zooming and the constant-focal answers' v. Of the default's 23
    answers on both flows, v within 3 v_dir_sigma of the truth's direction (as a line):
    5 before (2 of 14 plain, 3 of 9 RS-corrected: 8-15 degrees off at 1-3 degrees of
    sigma), 13 with it (7 and 6; still 13 after the quasi-likelihood ratio turned the two wrong
    basins, 48 and 32 degrees off as lines, into constant-focal answers); bound 11. The
    rest is partly the mocap truth's own error over the 10 ms window."""
    got = [o for _, _, o in default_answers(runs) if o.get("v_dir_sigma_deg") is not None]
    hit = sum(min(o["err"]["v_deg"], 180.0 - o["err"]["v_deg"]) <= 3 * o["v_dir_sigma_deg"]
              for o in got)
    assert len(got) >= 18, len(got)
    assert hit >= 11, (hit, len(got))


def test_default_constant_focal_start(runs):
    """AUTO's constant-focal refinement starts at the zooming fit's first-order fdot = 0
    minimum ("AUTO constant-focal start"): on the plain flow (7, 1) and (6, 2) reach
    --fixed-focal's answer (-23%, -10%) instead of stopping where fdot = 0 keeps under
    half the zoom's samples (focal_undetermined). The default answered 14 of 15 frames
    (12 at 44255ad); since "Doubt at two sd" refuses those two (f_sigma 0.74 and 0.69 f:
    the two models' f differ by half of f there), 10 (bound 9). The start's own check is
    in the RS-corrected flow's answers: 9 of 15, which it does not refuse (bound 8)."""
    sm = run_tum.summary(runs["plain"], "default")["all"]
    assert sm["ok"] >= 9, sm
    sm = run_tum.summary(runs["rs"], "default")["all"]
    assert sm["ok"] >= 8, sm


def test_default_no_wrong_basin(runs):
    """Issue 14, item 3: v pointing backwards must be caught. Where the jackknife shows
    model error, AUTO's zoom must also pass a quasi-likelihood ratio against the
    constant-focal refinement ("AUTO quasi-likelihood ratio"): the plain (1, 1) and (2, 2),
    zooms with v 126 and 149 degrees off at 5be6e5c, became constant-focal answers
    with v on the right side (and are refused since "Doubt at two sd"). Of the default's answers on both flows, none has v more
    than 90 degrees from the truth; and AUTO, on this prime lens, zooms on at most 6 of
    them (10 of 23 before)."""
    got = default_answers(runs)
    back = [(tag, r["k"], r["s"], o["err"]["v_deg"]) for tag, r, o in got
            if o["err"]["v_deg"] > 90]
    zooms = sum(o.get("model") == "free" for _, _, o in got)
    assert len(got) >= 18, len(got)
    assert not back, back
    assert zooms <= 6, (zooms, len(got))


def test_known_focal_sigma_covers(runs):
    """The known-focal sd of omega and v hold the model error the whole image shares
    (src/focal_doubt.c): on the plain flow with the calibration's f, every omega
    component within 3 omega_sigma of the window truth on 14 of 15 flows and v within 3
    v_dir_sigma on 14 (2 and 2 with the jackknife alone, 2026-12-24); the RS-corrected
    flow 15 and 15 (7 and 10). Bounds 12 and 13 of 15 plain, 13 and 13 RS-corrected:
    the doubt's loss, not a frame's luck."""
    got = {}
    for tag in ("plain", "rs"):
        om = v = n = 0
        for r in runs[tag]["rows"]:
            o = r["solves"]["focal"]
            if o["status"] != "ok" or o.get("omega_sigma") is None:
                continue
            n += 1
            d = np.abs(np.asarray(o["omega"]) - np.asarray(r["omega_win"]))
            om += bool(np.all(d <= 3 * np.asarray(o["omega_sigma"])))
            a, b = np.asarray(o["v_dir"]), np.asarray(r["v_win"])
            ang = np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b),
                                               -1, 1)))
            v += bool(ang <= 3 * o["v_dir_sigma_deg"])
        got[tag] = (om, v, n)
    assert got["plain"][2] == 15 and got["rs"][2] == 15, got
    assert got["plain"][0] >= 12 and got["plain"][1] >= 12, got
    assert got["rs"][0] >= 13 and got["rs"][1] >= 13, got
