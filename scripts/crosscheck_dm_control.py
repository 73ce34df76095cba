#!/usr/bin/env python3
"""Cross-check our swimmer against the DeepMind Control Suite's (outside CI).

    python3 -m venv /tmp/dmc && /tmp/dmc/bin/pip install dm_control
    cargo build --release -p host-sim
    /tmp/dmc/bin/python scripts/crosscheck_dm_control.py [--joints 5] [--ncap target/release/ncap]

Four checks, each printed with its verdict:

1. Model: every physical quantity of our generated MJCF (`ncap mjcf`) against
   dm_control's `swimmer.get_model_and_assets(N)`, both compiled by the same
   MuJoCo (the PyPI one dm_control pulls in): options, masses, inertias,
   body and joint frames, limits and their solver parameters, armature,
   damping, stiffness, gear and control ranges.
2. Dynamics: both models stepped from the zero state with the same random
   controls through dm_control's own `Physics.step(15)` (mj_step2, 14 x
   mj_step, mj_step1); the final states are compared.
3. The task: NCAP at its initial weights (an independent NumPy float32
   implementation of SWIMMER.md §1) swimming in dm_control's physics from
   the zero state, its return against `ncap eval --zero-state` (our Rust
   controller, our model, Debian's MuJoCo 2.2.2). The two engines differ in
   version, so agreement is to a tolerance, not to the bit.
4. The navigate task (`swimmer6`, `swimmer15`): our episode of NCAP with
   its fixed steering law from the zero state with the target where both
   MJCFs put it, (1, 1) (`ncap trace --task navigate --zero-state`), its
   controls replayed open loop in dm_control's physics; dm_control's own
   `Swimmer` task then computes the observations (`joints`, `to_target`)
   and the reward after every step, compared with ours step by step.
   Run with `--joints 5` and `--joints 14`.
"""

import argparse
import json
import subprocess
import sys

import mujoco
import numpy as np
from dm_control.suite import swimmer


def compile_ours(ncap, joints):
    xml = subprocess.check_output([ncap, "mjcf", "--joints", str(joints)]).decode()
    return mujoco.MjModel.from_xml_string(xml), xml


def compare_models(ours, theirs, joints):
    """Return a list of (quantity, max abs difference) for physical fields."""
    def body_ids(m):
        names = ["head"] + [f"segment_{k}" for k in range(joints)]
        return [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]

    def joint_ids(m):
        names = ["rootx", "rooty", "rootz"] + [f"joint_{k}" for k in range(joints)]
        return [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]

    rows = []
    for field in ["timestep", "density", "viscosity"]:
        rows.append((f"opt.{field}", abs(getattr(ours.opt, field) - getattr(theirs.opt, field))))
    rows.append(("opt.disableflags (contact)",
                 float((ours.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT) !=
                       (theirs.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT))))
    bo, bt = body_ids(ours), body_ids(theirs)
    for field in ["body_mass", "body_inertia", "body_pos", "body_quat", "body_ipos", "body_iquat"]:
        a, b = getattr(ours, field)[bo], getattr(theirs, field)[bt]
        rows.append((field, float(np.max(np.abs(a - b)))))
    jo, jt = joint_ids(ours), joint_ids(theirs)
    for field in ["jnt_type", "jnt_pos", "jnt_axis", "jnt_range", "jnt_limited",
                  "jnt_solref", "jnt_solimp", "jnt_stiffness"]:
        a, b = getattr(ours, field)[jo], getattr(theirs, field)[jt]
        rows.append((field, float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))))
    do = [ours.jnt_dofadr[j] for j in jo]
    dt = [theirs.jnt_dofadr[j] for j in jt]
    for field in ["dof_armature", "dof_damping", "dof_frictionloss"]:
        rows.append((field, float(np.max(np.abs(getattr(ours, field)[do] - getattr(theirs, field)[dt])))))
    ao = [mujoco.mj_name2id(ours, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor_{k}") for k in range(joints)]
    at = [mujoco.mj_name2id(theirs, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor_{k}") for k in range(joints)]
    for field in ["actuator_gear", "actuator_ctrlrange", "actuator_ctrllimited"]:
        a = np.asarray(getattr(ours, field)[ao], float)
        b = np.asarray(getattr(theirs, field)[at], float)
        rows.append((field, float(np.max(np.abs(a - b)))))
    return rows


def velocimeter(model, data, site):
    res = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, res, 1)
    return res[3:]


def zero_state(physics):
    with physics.reset_context():
        physics.data.qpos[:] = 0
        physics.data.qvel[:] = 0


def ncap_actions(q, t, joints):
    """SWIMMER.md §1 at the initial weights, in float32 like the chip."""
    f32 = np.float32
    limit = f32(2 * np.pi) / f32(joints + 1)
    od, ov = (f32(1), f32(0)) if t % 60 < 30 else (f32(0), f32(1))
    clamp = lambda z: np.clip(np.nan_to_num(z, nan=0.0), f32(0), f32(1)).astype(f32)
    actions = np.zeros(joints, dtype=f32)
    for i in range(joints):
        if i == 0:
            bd, bv = clamp(od), clamp(ov)
        else:
            qn = np.clip(f32(q[i - 1]) / limit, f32(-1), f32(1))
            bd, bv = clamp(max(qn, f32(0))), clamp(max(-qn, f32(0)))
        md = clamp(f32(1) * bd + f32(-1) * bv)
        mv = clamp(f32(1) * bv + f32(-1) * bd)
        actions[i] = md - mv
    return actions


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--joints", type=int, default=5)
    ap.add_argument("--ncap", default="target/release/ncap")
    ap.add_argument("--steps", type=int, default=1000)
    args = ap.parse_args()
    n = args.joints

    print(f"MuJoCo (PyPI, used by dm_control): {mujoco.__version__}")
    # dm_control counts links (bodies): its swimmer6 is our N = 5 joints.
    xml_dmc, assets = swimmer.get_model_and_assets(n + 1)
    theirs_model = mujoco.MjModel.from_xml_string(xml_dmc, assets)
    ours_model, ours_xml = compile_ours(args.ncap, n)

    print(f"\n1. model, N = {n}: max |ours - dm_control| per quantity")
    worst = 0.0
    for name, diff in compare_models(ours_model, theirs_model, n):
        worst = max(worst, diff)
        print(f"   {name:<28} {diff:.3g}")
    print(f"   verdict: {'IDENTICAL' if worst == 0 else 'DIFFERENT (max %.3g)' % worst}")

    print("\n2. dynamics: same random controls from the zero state, 300 control steps")
    from dm_control.rl.control import Physics  # noqa: F401  (dm_control's stepping)
    p_theirs = swimmer.Physics.from_xml_string(xml_dmc, assets)
    p_ours = swimmer.Physics.from_xml_string(ours_xml)
    for p in (p_theirs, p_ours):
        zero_state(p)
    rng = np.random.default_rng(0)
    for _ in range(300):
        u = rng.uniform(-1, 1, n)
        for p in (p_theirs, p_ours):
            p.set_control(u)
            p.step(15)
    dq = np.max(np.abs(p_theirs.data.qpos - p_ours.data.qpos))
    dv = np.max(np.abs(p_theirs.data.qvel - p_ours.data.qvel))
    print(f"   max |qpos diff| = {dq:.3g}, max |qvel diff| = {dv:.3g}")
    print(f"   verdict: {'IDENTICAL' if dq == 0 and dv == 0 else 'CLOSE' if dq < 1e-9 else 'DIFFERENT'}")

    print(f"\n3. task: NCAP initial weights from the zero state, {args.steps} control steps")
    p = swimmer.Physics.from_xml_string(xml_dmc, assets)
    zero_state(p)
    head = mujoco.mj_name2id(p.model.ptr, mujoco.mjtObj.mjOBJ_SITE, "head")
    q0 = p.model.ptr.jnt_qposadr[mujoco.mj_name2id(p.model.ptr, mujoco.mjtObj.mjOBJ_JOINT, "joint_0")]
    ret = 0.0
    for t in range(args.steps):
        a = ncap_actions(p.data.qpos[q0:q0 + n], t, n)
        p.set_control(a.astype(np.float64))
        p.step(15)
        v = -velocimeter(p.model.ptr, p.data.ptr, head)[1]
        ret += min(max(v / 0.1, 0.0), 1.0)
    out = subprocess.check_output([args.ncap, "eval", "--joints", str(n), "--zero-state",
                                   "--episodes", "1", "--steps", str(args.steps), "--json"])
    ours_ret = json.loads(out)["returns"][0]
    print(f"   dm_control + MuJoCo {mujoco.__version__} + NumPy NCAP: {ret:.3f}")
    print(f"   ours (Rust NCAP, our MJCF, MuJoCo 2.2.2):    {ours_ret:.3f}")
    print(f"   relative difference: {abs(ret - ours_ret) / max(abs(ret), 1e-9):.2e}")

    print(f"\n4. navigate task: our controls replayed in dm_control, {args.steps} control steps")
    import csv
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/nav.csv"
        subprocess.check_output([args.ncap, "trace", "--task", "navigate", "--joints", str(n),
                                 "--zero-state", "--steps", str(args.steps), "--out", path])
        rows = list(csv.DictReader(open(path)))
    p = swimmer.Physics.from_xml_string(xml_dmc, assets)
    zero_state(p)
    task = swimmer.Swimmer(random=0)
    tx, ty = float(rows[0]["target_x"]), float(rows[0]["target_y"])
    p.named.model.geom_pos["target", "x"], p.named.model.geom_pos["target", "y"] = tx, ty
    p.forward()
    worst = {"joints": 0.0, "to_target": 0.0, "reward": 0.0}
    ours_total = theirs_total = 0.0
    for k, r in enumerate(rows):
        p.set_control(np.array([float(r[f"a_{i}"]) for i in range(n)]))
        p.step(15)
        obs = task.get_observation(p)
        reward = task.get_reward(p)
        if k + 1 < len(rows):  # the angles the next step acted on
            ours_q = np.array([float(rows[k + 1][f"q_{i}"]) for i in range(n)])
            worst["joints"] = max(worst["joints"], float(np.max(np.abs(obs["joints"] - ours_q))))
        ours_t = np.array([float(r["to_target_x"]), float(r["to_target_y"])])
        worst["to_target"] = max(worst["to_target"], float(np.max(np.abs(obs["to_target"] - ours_t))))
        worst["reward"] = max(worst["reward"], abs(reward - float(r["reward"])))
        ours_total += float(r["reward"])
        theirs_total += reward
    print(f"   target at ({tx}, {ty}); max |ours - dm_control| over the episode:")
    for k in ("joints", "to_target", "reward"):
        print(f"   {k:<10} {worst[k]:.3g}")
    rel = abs(ours_total - theirs_total) / max(abs(theirs_total), 1e-9)
    print(f"   return: ours {ours_total:.6f}, dm_control {theirs_total:.6f} (relative {rel:.2e})")
    # Open loop, the two engine versions' rounding differences grow over
    # the episode (joints drift as much as to_target does); a wrong frame,
    # sign or reward shape would differ at once and by orders more.
    first = rows[0]
    print(f"   step 0: to_target ours ({first['to_target_x']}, {first['to_target_y']}), "
          f"reward ours {first['reward']}")
    close = rel < 1e-5 and worst["to_target"] < 1e-2
    print(f"   verdict: {'CLOSE (engine versions differ; see check 3)' if close else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
