"""``hrlkit replay``: a greedy episode of a run folder's policy, drawn as an animation.

The episode starts where the run's K-th evaluation episode starts (the same
generator, ``training.eval_seed``), and the learned policy drives it greedily
through :class:`hrlkit.policy.HierarchicalPolicy`, as a game would. Each frame
draws the simulator's :meth:`~hrlkit.simulator.Simulator.scene` over its
:meth:`~hrlkit.simulator.Simulator.draw_background`, with the active call
stack (Root first) and the return so far as the caption. GIF needs nothing
more than matplotlib (its Pillow writer); MP4 needs ffmpeg on the PATH.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .errors import RunError

#: Colours of the marks a scene names (others: crimson).
MARK_COLOURS = {"passenger": "forestgreen", "destination": "crimson"}
#: At most this many frames: a long episode is drawn every k-th step (every change of task is kept).
MAX_FRAMES = 400


def record_episode(hierarchy: Any, episode: int = 1) -> list[tuple[int, tuple, str, float]]:
    """(step, state, call stack, return so far) before every primitive step of a greedy episode, and at its end."""
    from .executor import call_name
    from .policy import HierarchicalPolicy

    sim = hierarchy.simulator
    rng = np.random.default_rng(hierarchy.training.get("eval_seed", 12345))
    s = sim.reset(rng)
    for _ in range(episode - 1):  # the evaluation draws each start from this generator, nothing else
        s = sim.reset(rng)
    policy = HierarchicalPolicy(hierarchy)
    policy.reset()
    nodes = hierarchy.nodes
    frames, ret = [], 0.0
    limit = hierarchy.training.get("eval_max_steps") or hierarchy.training.get("max_steps_per_episode")
    for step in range(limit or sim.max_steps):
        levels = policy.act(s)
        if not levels:
            break
        stack = " > ".join(call_name(nodes[d.task], d.params) for d in levels)
        frames.append((step, s, stack, ret))
        s, r, done, _ = sim.step(levels[-1].action, levels[-1].args)
        ret += r
        if done:
            break
    frames.append((len(frames), s, "(episode over)", ret))
    return frames


def _thin(frames: list, limit: int) -> list:
    """Every k-th frame, so at most about ``limit``, keeping each frame whose call stack changed and the last."""
    if len(frames) <= limit:
        return frames
    k = -(-len(frames) // limit)
    return [f for i, f in enumerate(frames) if i % k == 0 or i == len(frames) - 1 or f[2] != frames[i - 1][2]]


def replay(run_dir: str | Path, out: str | Path, episode: int = 1, fps: int = 10) -> dict[str, Any]:
    """Render the greedy episode to ``out`` (.gif or .mp4); returns what was drawn."""
    from matplotlib import animation

    from .job import load_policy_into, load_run_hierarchy
    from .runs import RunFolder

    out = Path(out)
    kind = out.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise RunError(f"--out {out}: write a .gif or an .mp4 file")
    if kind == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise RunError(f"--out {out}: an .mp4 needs ffmpeg on the PATH, which is not there; write a .gif")
    if episode < 1:
        raise RunError("--episode must be at least 1")
    if not out.parent.is_dir():
        raise RunError(f"--out {out}: no folder {out.parent}")
    folder = RunFolder(Path(run_dir))
    info = folder.read_json("run.json")
    command = info.get("command") if isinstance(info, dict) else None
    if command is not None:  # a plugin command's folder (hrlkit fleet): that command draws it
        return _replay_command(str(command), folder.root, out, episode, fps)
    h = load_run_hierarchy(folder)
    load_policy_into(h, folder.load_policy(), str(folder.root / "policy.pkl"))
    sim = h.simulator
    frames = record_episode(h, episode)
    if sim.scene(frames[0][1]) is None:
        raise RunError(f"simulator '{type(sim).__name__}' has no scene to draw (Simulator.scene); nothing to replay")
    shown = _thin(frames, MAX_FRAMES)

    def frame(i: int) -> dict[str, Any]:
        step, s, stack, ret = shown[i]
        scene = sim.scene(s) or {"agents": [], "marks": []}
        who = ", ".join(label for _, _, label in scene["agents"] + scene["marks"])
        return {**scene, "caption": f"step {step}: {stack}\nreturn {ret:.1f}   ({who})"}

    animate(out, sim.draw_background, [frame(i) for i in range(len(shown))], fps)
    return {"out": str(out), "frames": len(shown), "steps": len(frames) - 1, "return": frames[-1][3]}


def _replay_command(command: str, root: Path, out: Path, episode: int, fps: int) -> dict[str, Any]:
    from .errors import PluginError
    from .registry import get_registry

    cmd = get_registry().commands.get(command)
    if cmd is None or cmd.replay is None:
        why = "is not installed" if cmd is None else "cannot draw its runs (its Command has no replay)"
        raise RunError(f"{root} is a run of `hrlkit {command}`, and that command {why}")
    done = cmd.guarded(f"the replay of command '{command}'", cmd.replay, root, out, episode, fps)
    if not isinstance(done, dict) or not isinstance(done.get("line"), str):
        raise PluginError(
            f"the replay of command '{command}' of plugin '{cmd.plugin}' returned {type(done).__name__}; "
            'expected a dict with "line"'
        )
    return done


def animate(out: str | Path, draw_background: Any, frames: list[dict[str, Any]], fps: int = 10) -> Path:
    """Write ``frames`` over a background as a .gif or .mp4 (ffmpeg) animation.

    ``draw_background(ax)`` draws what does not move on a matplotlib Axes (a map); each frame is
    {"agents": [(x, y, label), ...], "marks": [(x, y, label), ...], "caption": text} in its coordinates:
    agents drawn as moving markers, marks (passengers, destinations) as targets coloured by label
    (:data:`MARK_COLOURS`), the caption under the picture.
    """
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out)
    fig = Figure()
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_background(ax)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    scale = 10.0 / max(abs(x1 - x0), abs(y1 - y0), 1e-9)  # the background's aspect, 10 inches on its long side
    width, height = max(4.0, abs(x1 - x0) * scale + 2), max(4.0, abs(y1 - y0) * scale + 2)
    lines = max((f["caption"].count("\n") + 1 for f in frames), default=1)
    below = 0.6 + 0.14 * lines  # inches under the axes: the x labels, then the caption (8 pt lines)
    fig.set_size_inches(width, height + below)
    fig.subplots_adjust(bottom=(below + 0.3) / (height + below), top=1.0 - 0.6 / (height + below))
    agents = ax.scatter([], [], s=160, marker="o", color="black", edgecolor="yellow", linewidth=2, zorder=20)
    marks = ax.scatter([], [], s=260, marker="X", color="crimson", zorder=19)
    caption = fig.text(0.02, (below - 0.35) / (height + below), "", fontsize=8, ha="left", va="top",
                       family="monospace", zorder=21)  # fmt: skip

    def draw(i: int) -> None:
        f = frames[i]
        agents.set_offsets([(x, y) for x, y, _ in f["agents"]] or np.empty((0, 2)))
        marks.set_offsets([(x, y) for x, y, _ in f["marks"]] or np.empty((0, 2)))
        marks.set_facecolor([MARK_COLOURS.get(label, "crimson") for _, _, label in f["marks"]])
        caption.set_text(f["caption"])

    fig.set_dpi(80)
    if out.suffix.lower() == ".gif":
        # The map is drawn once; each frame restores it and draws the moving parts alone (blitting).
        from PIL import Image

        for artist in (agents, marks, caption):
            artist.set_animated(True)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        images = []
        for i in range(len(frames)):
            canvas.restore_region(background)
            draw(i)
            for artist in (agents, marks, caption):
                fig.draw_artist(artist)
            images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
        images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    else:
        anim = animation.FuncAnimation(fig, draw, frames=len(frames), blit=False)
        anim.save(str(out), writer=animation.FFMpegWriter(fps=fps), dpi=80)
    return out
