"""runner_rejoin: a ``runner`` step or gap stride brought back onto the periodic gait, as
the thesis's strides are ("initial and final states ... constrained to precisely match
the nominal running gait", 4.2.4).

The continuation of :mod:`~contactopt.studies.runner_variants` ends with the stride's
final state free; :func:`rejoin_gait` then solves two strides, that stride followed by
the gait's own one on the new ground (:func:`append_gait_stride`, a warm start exact but
at the junction), whose whole final state but x is the gait's first state (z moved with
the ground), with the duration × ``DURATION_FACTOR``; the end penalized on one stride
first (``REJOIN_WEIGHTS``) only as a fallback. :func:`end_state_gap` measures how far an
end is from the gait (the study's ``*_rejoins_gait`` check: ≤ ``REJOIN_TOL``).

Why a module of its own: it is a second program on top of the variants' (two strides,
a fixed end), and it imports :mod:`~contactopt.studies.runner_variants`, which does not
import it back.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .runner_gait import SIDES
from .runner_variants import (gait_strides, keep_modes_options, polish_options,
                              solve_variant, strictly_feasible, variant_terrain)


def end_state_gap(gait, result, kind) -> tuple[float, float, float]:
    """max |state − the gait's first state (z moved with the ground)| at the variant's
    end (the gait's state any whole number of strides on: x excluded), over the whole
    state, the pose and the rates."""
    _, (_, dz) = variant_terrain(kind, gait.system, gait)
    dq = result.q[-1, 1:] - gait.q[0, 1:] - np.r_[dz, np.zeros(gait.system.nq - 2)]
    dv = result.v[-1] - gait.v[0]
    return (float(np.max(np.abs(np.r_[dq, dv]))), float(np.max(np.abs(dq))),
            float(np.max(np.abs(dv))))


def append_gait_stride(gait, result, dz: float = 0.0):
    """``result`` (a stride from the gait's first state) followed by one stride of the
    gait moved to start where ``result`` ends (x) on ground ``dz`` higher: a warm start of
    a longer variant, exact but at the junction (what ``result``'s end misses of the gait's
    state). The clutch states go along (the gait's: c, then the other leg's)."""
    shift = np.zeros(gait.system.nq)
    shift[0], shift[1] = result.q[-1, 0] - gait.q[0, 0], dz
    tail = gait_strides(gait, 1, shift)
    blocks = {name: np.vstack([getattr(result, name), tail[name][1:] if name in ("q", "v")
                               else tail[name]]) for name in tail if name != "h"}
    h = np.r_[result.h, tail["h"].ravel()]
    values = dict(result.program.values)
    for side, other in zip(SIDES, SIDES[::-1]):
        key = f"clutch_{side}_knee"
        values[key] = np.r_[result.program.values[key].ravel(),
                            gait.program.values[key].ravel(),
                            gait.program.values[f"clutch_{other}_knee"].ravel()][:, None]
    return dataclasses.replace(result, t=np.r_[0.0, np.cumsum(h)], h=h,
                               program=dataclasses.replace(result.program, values=values),
                               **blocks)


# the return onto the gait (:func:`rejoin_gait`, chosen here, measured in docs/trajopt.md):
# the strides' longest duration × DURATION_FACTOR (the quick gait's half period sits at
# its bound 0.26 s, so the gap's 0.4 m longer stride had to run 10.67 m/s and could not
# end at the gait's 9.9 m/s: with the factor 1 its two strides failed, with 1.2 they
# rejoin); the fallback's end-state penalty weights; the whole final state within
# REJOIN_TOL (it is posed as bounds, so it holds to rounding)
DURATION_FACTOR = 1.2
REJOIN_WEIGHTS = (1e4,)
REJOIN_TOL = 1e-6


def rejoin_gait(kind, n_steps, speed, duration, gait, options, good, **build):
    """Bring the free-end stride ``good`` (the full change; its attempt (result,
    clutches, system, problem)) back onto the periodic gait, as the thesis's strides are
    ("initial and final states ... constrained to precisely match the nominal running
    gait", 4.2.4): two strides, ``good``'s followed by the gait's own one on the new
    ground (:func:`append_gait_stride`, the warm start exact but at the junction), whose
    whole final state but x is the gait's first state (z moved with the ground), i.e.
    x_N = x_0 under the periodic map (4.23) applied twice; modes kept
    (:func:`keep_modes_options`), then the polish (:func:`polish_options`) if not
    strictly feasible. If that fails too, the fallback: one stride with the end state
    penalized (``build_variant(end_weight=w)``, w over ``REJOIN_WEIGHTS``, modes kept),
    then the two strides from it. All with the duration × ``DURATION_FACTOR``. Returns
    (strictly feasible, the last two-stride attempt, the last strictly feasible
    one-stride attempt (``good`` unless the fallback ran), a log of (label, status,
    iterations, feasible, s))."""
    kw = {**build, "fraction": 1.0, "start_fraction": 1.0,
          "duration_factor": DURATION_FACTOR}
    kept, log, one = keep_modes_options(options), [], good
    _, (_, dz) = variant_terrain(kind, gait.system, gait)
    two = {"strides": 2, "end": "gait", "end_rows": "state"}

    def solve(label, opts, start, **extra):
        attempt = solve_variant(kind, n_steps, speed, duration, gait, opts, start=start,
                                **{**kw, **extra})
        ok, _ = strictly_feasible(attempt[3], attempt[0], attempt[1])
        r = attempt[0]
        log.append((label, r.status.value, r.program.iterations, ok, r.program.solve_time_s))
        return ok, attempt

    def two_strides(tag):
        ok, attempt = solve(f"rejoin 2 strides{tag}", kept,
                            append_gait_stride(gait, one[0], dz), **two)
        if not ok:
            ok, attempt = solve(f"rejoin 2 strides{tag} polish", polish_options(options),
                                attempt[0], objective="stay", **two)
        return ok, attempt

    ok, attempt = two_strides("")
    if not ok:
        for w in REJOIN_WEIGHTS:
            done, penalized = solve(f"rejoin 1 stride w {w:g}", kept, one[0], end="free",
                                    end_weight=w)
            if done:
                one = penalized
        if one is not good:
            ok, attempt = two_strides(" from the penalized")
    return ok, attempt, one, log
