"""Closed-loop tables, figures and the animation (docs/closed_loop.md)."""

import logging
import os
import re
from collections.abc import Sequence

import numpy as np
import pandas as pd

from synergy_elbow.closed_loop.sim import ORACLE_MIN_PCT
from synergy_elbow.closed_loop.slices import BASELINES
from synergy_elbow.closed_loop.user import User

log = logging.getLogger(__name__)


def condition_order(conditions: Sequence[str]) -> list[str]:
    """intact, oracle, the exports in their order, compensation, locked (those present)."""
    rest = [c for c in dict.fromkeys(conditions) if c not in BASELINES]
    order = ("intact", "oracle", *rest, "compensation", "locked")
    return [c for c in order if c in set(conditions)]


MEASURES = (
    "movement_time_s",
    "path_efficiency",
    "shoulder_excursion_deg",
    "trunk_excursion_deg",
    "shoulder_displacement_cm",
)
"""The per-condition measures, each reported as the mean over episodes and the SD over
users of each user's mean (``<measure>_sd_users``)."""


def conditions_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per condition: episodes, touched, success (and its SD over users), the source's
    all-8 criterion (share of subject x block runs that touched all targets), movement time,
    path efficiency (straight / travelled), shoulder and trunk compensation and the
    shoulder's displacement, each with its spread over users, settling, and the gap to the
    oracle."""
    episodes = episodes.assign(path_efficiency=1.0 / episodes["path_ratio"])
    runs = episodes.groupby(["condition", "subject", "repetition"])["touched"].all()
    all8 = runs.groupby("condition").agg(["sum", "size"])
    g = episodes.groupby("condition")
    per_user = episodes.groupby(["condition", "subject"])
    out = pd.DataFrame(
        {
            "episodes": g.size(),
            "touched": g["touched"].sum().astype("int64"),
            "success_pct": 100 * g["touched"].mean(),
            "success_pct_sd_users": 100 * per_user["touched"].mean().groupby("condition").std(),
            "all_targets_runs": all8["sum"].astype("int64"),
            "runs": all8["size"].astype("int64"),
            "path_ratio": g["path_ratio"].mean(),
            "settled_pct": 100 * g["settled"].mean(),
        }
    )
    for name in MEASURES:
        out[name] = g[name].mean()
        out[f"{name}_sd_users"] = per_user[name].mean().groupby("condition").std()
    oracle = out["success_pct"].get("oracle", np.nan)
    out["gap_to_oracle_pct"] = out["success_pct"] - oracle
    order = condition_order(out.index)
    return out.loc[order].reset_index().rename(columns={"index": "condition"})


def learning_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """The learning curves: per condition and block, success and movement time (means over
    episodes) and the trunk's compensation, with the SD over users of each user's mean."""
    per_user = (
        episodes.groupby(["condition", "block", "subject"])
        .agg(
            success_pct=("touched", "mean"),
            movement_time_s=("movement_time_s", "mean"),
            trunk_excursion_deg=("trunk_excursion_deg", "mean"),
        )
        .assign(success_pct=lambda d: 100 * d["success_pct"])
    )
    by = per_user.groupby(["condition", "block"])
    out = by.mean().join(by.std().add_suffix("_sd_users")).reset_index()
    rank = out["condition"].map({c: k for k, c in enumerate(condition_order(out["condition"]))})
    return out.assign(rank=rank).sort_values(["rank", "block"]).drop(columns="rank")


def best_model(table: pd.DataFrame) -> str | None:
    """The export that touched most (ties: the shorter movement time)."""
    models = table[~table["condition"].isin(BASELINES)]
    if models.empty:
        return None
    ranked = models.sort_values(["touched", "movement_time_s"], ascending=[False, True])
    return str(ranked["condition"].iloc[0])


GOAL = {"success_pct": 99.0, "movement_time_ratio": 1.10, "trunk_excursion_deg": 5.0}
"""Issue 26's goal for the best strategy other than intact and oracle: success at least
99 %, movement time within 10 % of the intact user's, trunk excursion within 5 deg of it."""


def goal_check(table: pd.DataFrame, condition: str | None = None) -> dict:
    """The best strategy other than intact and oracle (most touched, then the shortest
    movement time), or the ``condition`` named, against ``GOAL``: its values, each
    criterion met or not ({} where there is none)."""
    by = table.set_index("condition")
    if condition is not None:
        if condition not in by.index or "intact" not in by.index:
            return {}
        best = by.loc[condition]
    else:
        others = by.drop(index=[c for c in ("intact", "oracle") if c in by.index])
        if others.empty:
            return {}
        ranked = others.sort_values(["success_pct", "movement_time_s"], ascending=[False, True])
        best = ranked.iloc[0]
    ratio = best["movement_time_s"] / by.loc["intact", "movement_time_s"]
    return {
        "condition": str(best.name),
        "success_pct": float(best["success_pct"]),
        "movement_time_ratio": float(ratio),
        "trunk_excursion_deg": float(best["trunk_excursion_deg"]),
        "met": {
            "success_pct": bool(best["success_pct"] >= GOAL["success_pct"]),
            "movement_time_ratio": bool(ratio <= GOAL["movement_time_ratio"]),
            "trunk_excursion_deg": bool(
                abs(best["trunk_excursion_deg"]) <= GOAL["trunk_excursion_deg"]
            ),
        },
    }


def _against_goal(check: dict, *, limits: bool = False) -> str:
    """A ``goal_check`` as the summary words it, with each criterion's limit if asked."""
    bounds = (
        f"at least {GOAL['success_pct']:.0f} %",
        f"at most {GOAL['movement_time_ratio']:.2f}",
        f"within ±{GOAL['trunk_excursion_deg']:.0f}°",
    )
    success, time, trunk = (f" ({b})" if limits else "" for b in bounds)
    verdict = "met" if all(check["met"].values()) else "not met"
    return (
        f"success {check['success_pct']:.0f} %{success}, movement time "
        f"{check['movement_time_ratio']:.2f} of the intact user's{time}, trunk range "
        f"{check['trunk_excursion_deg']:+.1f}° beyond it{trunk}: **{verdict}**"
    )


def plot_success(table: pd.DataFrame, episodes: pd.DataFrame, path: str) -> None:
    """Success per condition (bars: all users; dots: each user) and the movement times of
    the touched reaches (boxes over reaches, dots: each user's mean)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = list(table["condition"])
    users = episodes.groupby(["condition", "subject"]).agg(
        success=("touched", "mean"), time=("movement_time_s", "mean")
    )
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    a.bar(order, table["success_pct"], color="tab:blue", alpha=0.6)
    times = [episodes.loc[episodes["condition"] == c, "movement_time_s"].dropna() for c in order]
    b.boxplot(times, tick_labels=order)
    for k, c in enumerate(order):
        mine = users.loc[c] if c in users.index.get_level_values(0) else users.iloc[:0]
        jitter = np.linspace(-0.15, 0.15, max(len(mine), 1))[: len(mine)]
        a.scatter(k + jitter, 100 * mine["success"], color="k", s=12, zorder=3)
        b.scatter(k + 1 + jitter, mine["time"], color="k", s=12, zorder=3)
    a.set_ylabel("targets touched (%): all users (bar), each user (dots)")
    a.set_ylim(0, 105)
    b.set_ylabel("movement time of touched reaches (s)")
    for ax in (a, b):
        ax.tick_params(axis="x", rotation=30)
    fig.suptitle("Closed loop: success and movement time per condition, spread over users")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_learning(learning: pd.DataFrame, path: str) -> None:
    """The learning curves: success and movement time per block, each condition a line
    (mean over users, band: SD over users)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    columns = ("success_pct", "movement_time_s", "trunk_excursion_deg")
    labels = ("targets touched (%)", "movement time (s)", "trunk range beyond intact (deg)")
    for condition, rows in learning.groupby("condition", sort=False):
        for ax, column in zip(axes, columns, strict=True):
            mean, sd = rows[column].to_numpy(float), rows[f"{column}_sd_users"].to_numpy(float)
            line = ax.plot(rows["block"], mean, marker="o", label=condition)[0]
            ax.fill_between(rows["block"], mean - sd, mean + sd, color=line.get_color(), alpha=0.15)
    for ax, label in zip(axes, labels, strict=True):
        ax.set_xlabel("block (every target once)")
        ax.set_ylabel(label)
        ax.set_xticks(sorted(learning["block"].unique()))
    axes[0].set_ylim(0, 105)
    axes[0].legend(fontsize=7)
    fig.suptitle("Closed loop: learning the prosthesis over blocks (mean, band: SD over users)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_paths(frames: pd.DataFrame, targets: dict, path: str, *, subject: str) -> None:
    """Fingertip paths of one subject's reaches, anterior-superior and anterior-lateral."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    part = frames[(frames["subject"] == subject) & (frames["repetition"] == 1)]
    order = condition_order(part["condition"].unique())
    fig, axes = plt.subplots(2, len(order), figsize=(3.2 * len(order), 6.4), squeeze=False)
    colors = plt.get_cmap("tab10")
    for j, cond in enumerate(order):
        rows = part[(part["condition"] == cond) & (part["phase"] == "reach")]
        for k, (target, ep) in enumerate(rows.groupby("target")):
            for i, (u, v) in enumerate((("x_m", "y_m"), ("x_m", "z_m"))):
                ax = axes[i, j]
                ax.plot(ep[u], ep[v], color=colors(k), lw=1)
                t = targets[int(target)]
                ax.plot(t[0], t[1 if v == "y_m" else 2], "o", color=colors(k), ms=6, mfc="none")
        axes[0, j].set_title(cond)
        axes[0, j].set_xlabel("anterior x (m)")
        axes[0, j].set_ylabel("superior y (m)")
        axes[1, j].set_xlabel("anterior x (m)")
        axes[1, j].set_ylabel("lateral z (m)")
        for ax in axes[:, j]:
            ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(f"Closed loop, {subject}: fingertip paths to the 8 targets (circles)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _episode_frames(frames: pd.DataFrame, condition: str, step: int) -> pd.DataFrame:
    part = frames[frames["condition"] == condition].sort_values(["target", "phase", "t_s"])
    return part[part.groupby("target").cumcount() % step == 0]


SCENE_PANEL = (640, 360)
"""Width and height of one condition's panel; two panels a row, so 4 conditions fill
1280 x 720."""
TRUNK_HINGES = (("tr_rot", "0 1 0", 1.0), ("tr_bend", "1 0 0", 1.0), ("tr_flex", "0 0 1", -1.0))
"""The scene's trunk hinges, outermost first, with the sign of each angle: the order and
signs of ``user.trunk_matrix`` (``Ry(tr_rot) Rx(tr_bend) Rz(-tr_flex)``)."""
HEAD_HINGES = (("hd_y", "0 1 0"), ("hd_x", "0 0 1"), ("hd_z", "1 0 0"))
"""The head's hinges, outermost first: ``R_head = Ry(hd_y) Rz(hd_x) Rx(hd_z)``
(docs/conventions.md)."""
TARGET_COLOURS = {
    "waiting": (0.6, 0.6, 0.6, 0.5),
    "current": (0.95, 0.1, 0.1, 0.95),
    "touched": (0.2, 0.8, 0.2, 0.9),
}
"""A target grey until it is the one to reach, red then, green once touched."""


def _v(p) -> str:
    return " ".join(f"{float(x):.5f}" for x in p)


def _arm_body(user: User, at: np.ndarray) -> str:
    """The study-2 MJCF's right arm (its joints and segments), placed at ``at`` in its
    parent's frame."""
    from synergy_elbow.cohort.geometry import p3_rest
    from synergy_elbow.drl.arm import ArmConfig, build_mjcf

    xml = build_mjcf(ArmConfig(), user.traits.segments, p3_rest(user.cohort, user.traits), {})
    arm = xml[xml.index('<body name="upper_arm"') : xml.index("</worldbody>")].rstrip()
    head, rest = arm.split(">", 1)
    return re.sub(r'pos="[^"]*"', f'pos="{_v(at)}"', head, count=1) + ">" + rest


def _camera(user: User) -> str:
    """A camera in front of, above and to the right of the reaching workspace."""
    centre = np.asarray(user.traits.segments.shoulder, float) + np.array([0.35, -0.15, 0.05])
    pos = centre + np.array([1.7, 0.45, 0.55])
    forward = (centre - pos) / np.linalg.norm(centre - pos)
    up = np.array([0.0, 1.0, 0.0]) - forward * forward[1]
    up /= np.linalg.norm(up)
    light = centre + np.array([0.5, 1.5, 0.5])
    return (
        f'<camera name="view" pos="{_v(pos)}" xyaxes="{_v((*np.cross(forward, up), *up))}"/>'
        f'<light pos="{_v(light)}" dir="-0.3 -1 -0.3" diffuse="0.8 0.8 0.8"/>'
    )


def _chair(hip: np.ndarray) -> str:
    """A chair under the hip and a floor, m (the seat 0.45 m above the floor)."""
    seat = hip[1] - 0.05
    floor = seat - 0.45
    wood = 'rgba="0.45 0.3 0.2 1"'
    return (
        f'<geom name="floor" type="plane" pos="0 {floor:.4f} 0" zaxis="0 1 0" size="3 3 0.1" '
        'material="floor"/>'
        f'<geom name="seat" type="box" pos="{hip[0] - 0.05:.4f} {seat - 0.03:.4f} 0" '
        f'size="0.24 0.03 0.24" {wood}/>'
        f'<geom name="chair_back" type="box" pos="{hip[0] - 0.3:.4f} {seat + 0.25:.4f} 0" '
        f'size="0.03 0.28 0.24" {wood}/>'
        f'<geom name="chair_legs" type="box" pos="{hip[0] - 0.05:.4f} {(seat + floor) / 2:.4f} 0" '
        f'size="0.2 {(seat - floor) / 2 - 0.03:.4f} 0.2" {wood}/>'
    )


def _body(user: User) -> str:
    """The trunk about the hip (3 hinges) with the shoulders, the left arm at rest, the head
    that turns (3 hinges) and the right arm of the closed loop."""
    seg, hip = user.traits.segments, np.asarray(user.traits.hip_m, float)
    right, left = np.asarray(seg.shoulder, float) - hip, np.asarray(seg.shoulder, float) - hip
    left[2] = -left[2]
    elbow = left + np.array([0.02, -seg.upper_arm_m, -0.02])
    wrist = elbow + np.array([seg.forearm_m, 0.0, 0.04])
    neck = -hip + np.array([0.0, 0.03, 0.0])
    eye_y = 0.12 * user.traits.stature_m - 0.03  # cohort.head's eye, above the neck
    skin, cloth = 'rgba="0.85 0.66 0.55 1"', 'rgba="0.25 0.35 0.55 1"'
    trunk = "".join(
        f'<joint name="{n}" type="hinge" axis="{a}" range="-90 90"/>' for n, a, _ in TRUNK_HINGES
    )
    head = "".join(
        f'<joint name="{n}" type="hinge" axis="{a}" range="-90 90"/>' for n, a in HEAD_HINGES
    )
    return f"""<body name="trunk" pos="{_v(hip)}">{trunk}
      <geom name="torso" type="capsule" fromto="0 0.05 0 {_v(neck)}" size="0.13" {cloth}/>
      <geom name="shoulders" type="capsule" fromto="{_v(left)} {_v(right)}" size="0.05"
            {cloth}/>
      <geom name="left_upper_arm" type="capsule" fromto="{_v(left)} {_v(elbow)}" size="0.045"
            {skin}/>
      <geom name="left_forearm" type="capsule" fromto="{_v(elbow)} {_v(wrist)}" size="0.035"
            {skin}/>
      <body name="head" pos="{_v(neck)}">{head}
        <geom name="neck" type="capsule" fromto="0 0 0 0 0.08 0" size="0.05" {skin}/>
        <geom name="skull" type="sphere" pos="0 {eye_y + 0.02:.4f} 0" size="0.1" {skin}/>
        <geom name="nose" type="sphere" pos="0.1 {eye_y:.4f} 0" size="0.02" {skin}/>
      </body>
      {_arm_body(user, right)}
    </body>"""


def _scene_xml(user: User) -> str:
    """The seated user as a reader recognises it: chair and floor, the trunk that leans, the
    head that turns, the left arm at rest, the right arm of the closed loop and the eight
    targets (Y up, the world: the upright thorax frame)."""
    targets = "".join(
        f'<site name="target{k}" pos="{_v(p)}" size="0.03" rgba="0.6 0.6 0.6 0.5"/>'
        for k, p in sorted(user.targets.items())
    )
    width, height = SCENE_PANEL
    return f"""<mujoco model="closed_loop_scene">
  <compiler angle="degree" autolimits="true"/>
  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.5 0.5 0.5"/>
    <global offwidth="{width}" offheight="{height}"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.8" rgb2="0.7 0.7 0.68"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    {_camera(user)}
    {_chair(np.asarray(user.traits.hip_m, float))}
    {targets}
    {_body(user)}
  </worldbody>
</mujoco>"""


def _scene_qpos(model, row) -> np.ndarray:
    """The scene's joint angles (rad) of one frame: trunk, head, arm (0 where absent)."""
    import mujoco

    qpos = np.zeros(model.nq)
    signs = {n: sign for n, _, sign in TRUNK_HINGES}
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        value = float(row[name]) if name in row.index else 0.0
        qpos[model.jnt_qposadr[j]] = np.deg2rad(value * signs.get(name, 1.0))
    return qpos


def _target_states(seq: pd.DataFrame, i: int, user: User, radius_m: float) -> dict[int, str]:
    """Each target's state at frame ``i`` (``TARGET_COLOURS``' keys)."""
    upto = seq.iloc[: i + 1]
    states = {k: "waiting" for k in user.targets}
    for target, part in upto.groupby("target"):
        tip = part[["x_m", "y_m", "z_m"]].to_numpy(float)
        if (np.linalg.norm(tip - user.targets[int(target)], axis=1) <= radius_m).any():
            states[int(target)] = "touched"
    current = int(seq.iloc[i]["target"])
    if states[current] != "touched":
        states[current] = "current"
    return states


def _mujoco_frames(
    user: User, sequences: dict[str, pd.DataFrame], *, radius_m: float = 0.05
) -> list:
    """Offscreen MuJoCo renders (EGL) of the seated scene, the conditions in a grid of
    ``SCENE_PANEL`` panels two a row, each labelled."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(_scene_xml(user))
    data = mujoco.MjData(model)
    width, height = SCENE_PANEL
    renderer = mujoco.Renderer(model, height, width)
    sites = {k: model.site(f"target{k}").id for k in user.targets}
    out = []
    for i in range(max(len(s) for s in sequences.values())):
        images = []
        for seq in sequences.values():
            k = min(i, len(seq) - 1)
            for target, state in _target_states(seq, k, user, radius_m).items():
                model.site_rgba[sites[target]] = TARGET_COLOURS[state]
            data.qpos[:] = _scene_qpos(model, seq.iloc[k])
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera="view")
            images.append(renderer.render().copy())
        out.append(_grid(images, list(sequences), (width, height)))
    renderer.close()
    return out


def _grid(images: list[np.ndarray], names: Sequence[str], panel: tuple[int, int]) -> np.ndarray:
    """The panels two a row (white where the last row is short), each with its condition's
    name in large type."""
    from PIL import Image, ImageDraw, ImageFont

    width, height = panel
    cols = 2 if len(images) > 1 else 1
    rows = -(-len(images) // cols)
    canvas = Image.new("RGB", (cols * width, rows * height), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default(size=28)
    for k, (image, name) in enumerate(zip(images, names, strict=True)):
        x, y = (k % cols) * width, (k // cols) * height
        canvas.paste(Image.fromarray(image), (x, y))
        draw.rectangle((x, y, x + 16 + 16 * len(name), y + 40), fill=(0, 0, 0))
        draw.text((x + 8, y + 4), name, fill=(255, 255, 255), font=font)
    return np.asarray(canvas)


def _matplotlib_frames(user: User, sequences: dict[str, pd.DataFrame], size: int) -> list:
    """The fallback where offscreen GL cannot run: a 3D stick figure per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from synergy_elbow.kinematics import arm_points

    targets = np.array([user.targets[k] for k in sorted(user.targets)])
    n = max(len(s) for s in sequences.values())
    fig = plt.figure(figsize=(3 * len(sequences), 3), dpi=size / 3)
    axes = [
        fig.add_subplot(1, len(sequences), k + 1, projection="3d") for k in range(len(sequences))
    ]
    out = []
    for i in range(n):
        for ax, (name, seq) in zip(axes, sequences.items(), strict=True):
            row = seq.iloc[min(i, len(seq) - 1)]
            pts = arm_points(
                {c: row[c] for c in ("sh_x", "sh_y", "sh_z", "el_x", "el_y")}, user.traits.segments
            )
            chain = np.array([pts[k] for k in ("shoulder", "elbow", "wrist", "fingertip")])
            ax.cla()
            ax.plot(chain[:, 0], chain[:, 2], chain[:, 1], "-o", color="tab:brown", lw=3, ms=3)
            ax.scatter(targets[:, 0], targets[:, 2], targets[:, 1], color="tab:green", s=20)
            ax.set_title(name, fontsize=9)
            ax.set_xlim(-0.2, 0.8), ax.set_ylim(-0.2, 0.7), ax.set_zlim(-0.7, 0.3)
            ax.set_axis_off()
        fig.canvas.draw()
        out.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return out


def animate(
    frames: pd.DataFrame,
    user: User,
    conditions: Sequence[str],
    gif_path: str,
    still_path: str,
    *,
    fps: int = 12,
    size: int = 240,
) -> str:
    """A GIF of one subject reaching every target, the conditions side by side, and a
    still frame (PNG); rendered by MuJoCo offscreen (EGL), or matplotlib 3D where offscreen
    GL fails. Returns the renderer used."""
    from PIL import Image

    step = max(int(round(120 / fps)), 1)
    sequences = {c: _episode_frames(frames, c, step) for c in conditions}
    try:
        images, renderer = _mujoco_frames(user, sequences), "mujoco-egl"
    except Exception as err:  # no GL context on this machine
        log.warning("MuJoCo offscreen rendering failed (%s); falling back to matplotlib", err)
        images, renderer = _matplotlib_frames(user, sequences, size), "matplotlib"
    pictures = [Image.fromarray(im) for im in images]
    pictures[len(pictures) // 2].save(still_path)
    frames_gif = _shared_palette(pictures)
    tmp = gif_path + ".tmp.gif"
    frames_gif[0].save(
        tmp,
        save_all=True,
        append_images=frames_gif[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=True,
    )
    os.replace(tmp, gif_path)
    return renderer


def _shared_palette(pictures: list, *, colours: int = 128, samples: int = 8) -> list:
    """The frames on one palette of ``colours`` drawn from ``samples`` frames across the
    sequence, without dithering: a 1280 x 720 animation about a quarter of the size of
    per-frame palettes (17 MB against 4-5 MB measured for 188 frames)."""
    from PIL import Image

    picks = [pictures[k] for k in np.linspace(0, len(pictures) - 1, samples).astype(int)]
    width, height = picks[0].size
    mosaic = Image.new("RGB", (width, height * len(picks) + 30))
    for k, picture in enumerate(picks):
        mosaic.paste(picture, (0, k * height))
    for k, rgba in enumerate(TARGET_COLOURS.values()):  # the targets' states stay exact
        colour = tuple(int(255 * c) for c in rgba[:3])
        mosaic.paste(colour, (k * 60, height * len(picks), k * 60 + 60, height * len(picks) + 30))
    palette = mosaic.quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
    return [p.quantize(palette=palette, dither=Image.Dither.NONE) for p in pictures]


def _sd(value: float, spec: str) -> str:
    """An SD over users, or n/a for a single user."""
    return "n/a" if not np.isfinite(value) else format(value, spec)


def _goal_lines(by: pd.DataFrame) -> list[str]:
    """Each goal-error condition (``<export>@<error>``) beside its export with the goal
    exact, and each goal export beside the shoulder-only G-Model of its input set."""
    errors = [c for c in by.index if "@" in c]
    goals = [c for c in by.index if c.startswith("goal_") and "@" not in c]
    if not goals:
        return []

    def mt(c: str) -> str:
        v = by.loc[c, "movement_time_s"]
        return "n/a" if not np.isfinite(v) else f"{v:.2f} s"

    lines = ["", "The movement goal as an input (docs/closed_loop.md, goal exports):", ""]
    for c in goals:
        g = "g_" + c.partition("_")[2]
        ref = f"; `{g}` {by.loc[g, 'success_pct']:.0f} %, {mt(g)}" if g in by.index else ""
        lines.append(f"- `{c}`: {by.loc[c, 'success_pct']:.0f} %, {mt(c)}{ref}")
    for c in errors:
        clean = c.partition("@")[0]
        lines.append(
            f"- `{c}`: {by.loc[c, 'success_pct']:.0f} %, {mt(c)} (the goal exact: "
            f"{by.loc[clean, 'success_pct']:.0f} %, {mt(clean)})"
        )
    return lines


def summary_markdown(
    table: pd.DataFrame,
    *,
    synthetic: bool,
    renderer: str,
    radius_m: float,
    last: tuple[int, pd.DataFrame] | None = None,
) -> str:
    """The closed-loop results beside the source's claim (SPEC §8: the amputee, in VR,
    reached every target), with the synthetic-data caveat; ``last``: the last block's
    number and its :func:`conditions_table` (more than one block), whose goal check is
    given beside the whole run's (the user has learned the prosthesis by then)."""
    caveat = (
        "**The data are synthetic**: the users are the project's simulated P3 subjects "
        "(docs/cohort.md) moved by a motor-control model (docs/closed_loop.md), not people; "
        "nothing in either refers to the models being tested. Compare conditions, not values."
        if synthetic
        else "Users: simulated from the configured recordings' arms (docs/closed_loop.md)."
    )
    lines = [
        "# Closed-loop virtual amputee: the source's reaching test, simulated",
        "",
        caveat,
        "",
        "The source (SPEC §8): the amputee streamed shoulder and head angles live, the generic "
        "model drove the virtual elbow, and the virtual arm reached every target. Here every "
        f"condition runs the same users, targets and noise; touched = the fingertip within "
        f"{radius_m * 100:.0f} cm of the target within the time limit.",
        "",
        "| condition | touched | success (SD over users) | all 8 touched (runs) | movement time "
        "| path efficiency | shoulder excursion beyond intact | trunk range beyond intact "
        "| shoulder displacement | settled |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in table.itertuples(index=False):
        mt = "n/a" if not np.isfinite(r.movement_time_s) else f"{r.movement_time_s:.2f} s"
        lines.append(
            f"| {r.condition} | {r.touched} of {r.episodes} | {r.success_pct:.0f} % "
            f"({_sd(r.success_pct_sd_users, '.0f')} %) | {r.all_targets_runs} of {r.runs} | {mt} "
            f"| {r.path_efficiency:.2f} | {r.shoulder_excursion_deg:+.1f}° "
            f"| {r.trunk_excursion_deg:+.1f}° | {r.shoulder_displacement_cm:.1f} cm "
            f"| {r.settled_pct:.0f} % |"
        )
    best = best_model(table)
    by = table.set_index("condition")
    intact, oracle = by.loc["intact"], by.loc["oracle"]
    goal = goal_check(table)
    if goal:
        lines += [
            "",
            f"The goal (issue 26) for the best strategy other than intact and oracle, "
            f"`{goal['condition']}` here: {_against_goal(goal, limits=True)}.",
        ]
    bound = goal_check(table, "oracle")
    if bound:
        lines += [
            "",
            f"The oracle against the same goal (a perfect predictor of the intact elbow on "
            f"the models' path: what following the intact elbow through this visual delay "
            f"and actuator lag costs): {_against_goal(bound)}.",
        ]
    late = goal_check(last[1]) if last is not None else {}
    if late:
        lines += [
            "",
            f"In the last block (block {last[0]}, every target once more, the user's internal "
            f"model of the prosthesis learned over the blocks before): the best strategy is "
            f"`{late['condition']}`, {_against_goal(late)}. Per block: "
            "`learning.parquet`, `learning.png`.",
        ]
    valid = oracle["success_pct"] >= ORACLE_MIN_PCT
    lines += [
        "",
        f"Intact touched {int(intact['touched'])} of {int(intact['episodes'])} (the upper "
        "bound of this user model); the locked elbow shows what the trunk alone achieves "
        "with a passive elbow." + (f" The best export here is `{best}`." if best else ""),
        "",
        f"The oracle, a perfect predictor (the intact arm's elbow as the command) on the "
        f"models' path (visual delay, actuator lag), touched {int(oracle['touched'])} of "
        f"{int(oracle['episodes'])} ({oracle['success_pct']:.0f} %): "
        + (
            f"at least {ORACLE_MIN_PCT:.0f} %, so the simulated user can judge the models; a "
            "model's gap to the oracle is its own cost:"
            if valid
            else f"**below {ORACLE_MIN_PCT:.0f} %: the simulated user, not the models, limits "
            "these numbers; do not judge the models on them**. Gaps to the oracle:"
        ),
        "",
        *[
            f"- `{r.condition}`: {r.gap_to_oracle_pct:+.0f} percentage points"
            for r in table.itertuples(index=False)
            if r.condition not in ("intact", "oracle")
        ],
        *_goal_lines(by),
        "",
        f"The animation ({renderer}) shows one user reaching every target with the intact arm, "
        "the oracle, the locked elbow and the best export side by side.",
    ]
    return "\n".join(lines) + "\n"
