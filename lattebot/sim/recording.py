"""What the browser replay (``lattebot view``) needs from a brew, recorded while it runs.

:class:`BrewRecorder` is one more per-setpoint observer of the workcell (``Workcell.observers``):
it only reads the simulation, so the brew's results do not change. It keeps

- the props' world poses (table, cup, pitcher, espresso machine, serving spot) and the four finger
  joints at :data:`RATE_HZ`, with the visible liquid surfaces in the cup and the pitcher (pose,
  radius, depth, shown or not) and the vessels' contents (ml);
- the props' shapes once, from the compiled model (boxes, cylinders, spheres, meshes: type, size,
  pose in the body frame, colour);
- both wrists' F/T readings (sensor frames, as read, N and N m) from the brew's own log, at the
  same samples;
- the executed pour (poured, weighed and planned volume, ml) and the latte-art simulation's
  top view of the surface as it forms (:meth:`latte_frame`, JPEG), with their place on the job's clock.

:meth:`BrewRecorder.save` writes it all into one ``recording.npz`` (compressed NumPy, no pickles).
Times are the report's clock: seconds since the brew started (``report.json`` steps and events);
``trajectory.csv``'s time 0 is the first setpoint, ``trajectory_offset_s`` later. Positions in
metres in the MuJoCo world frame (the URDF's ``world``; the table top is z = 0), quaternions
(w, x, y, z).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from lattebot.errors import LattebotError

#: Samples per second of the props' poses (every 10th 250 Hz setpoint).
RATE_HZ = 25.0
SETPOINT_HZ = 250.0
#: The props, in the order of the recorded pose arrays.
PROP_BODIES = ("table", "cup", "pitcher", "espresso_machine", "serving_spot")
#: The vessels whose liquid surface is shown.
LIQUIDS = ("cup", "pitcher")
#: Edge (px) of the latte frames, and which of the latte simulation's 15 Hz frames are kept (5 Hz).
LATTE_PX = 128
LATTE_EVERY = 3
FORMAT_VERSION = 1
FILENAME = "recording.npz"

_GEOM_TYPES = {2: "sphere", 3: "capsule", 5: "cylinder", 6: "box", 7: "mesh"}


class RecordingError(LattebotError):
    """The recording could not be made or read."""


def _quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


class BrewRecorder:
    """Per-setpoint observer (append it to ``cell.observers`` before the brew runs)."""

    def __init__(self, cell) -> None:  # type: ignore[no-untyped-def]
        import mujoco

        m = cell.model
        self.cell = cell
        self.every = int(round(SETPOINT_HZ / RATE_HZ))
        bid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        self._bodies = np.array([bid(n) for n in PROP_BODIES])
        self._liquid_geoms = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{v}_liquid_surface")
                                       for v in LIQUIDS])
        self._cup = bid("cup")
        self._fingers = np.asarray(cell.finger_qadr)[:, 0]  # one jaw per gripper (the URDF mimics the other)
        self._count = 0
        self.setpoint_t: list[float] = []
        self.cup_zz: list[float] = []  # the cup's z axis, world z component, at every setpoint
        self.samples: dict[str, list] = {k: [] for k in ("t", "pos", "quat", "fingers", "liquid_pos", "liquid_quat",
                                                        "liquid_size", "liquid_shown", "liquid_ml")}
        self.latte: dict[str, list] = {"t": [], "radius": [], "jpeg": []}
        self._latte_calls = 0
        self.geometry = self._geometry()

    # -- during the brew
    def __call__(self, servo) -> None:  # type: ignore[no-untyped-def]
        c = self.cell
        d, m = c.data, c.model
        self.setpoint_t.append(float(d.time))
        self.cup_zz.append(float(d.xmat[self._cup][8]))
        self._count += 1
        if (self._count - 1) % self.every:
            return
        s = self.samples
        s["t"].append(float(d.time))
        s["pos"].append(d.xpos[self._bodies].copy())
        s["quat"].append(d.xquat[self._bodies].copy())
        s["fingers"].append(d.qpos[self._fingers].copy())
        g = self._liquid_geoms
        s["liquid_pos"].append(d.geom_xpos[g].copy())
        s["liquid_quat"].append(np.array([_quat(d.geom_xmat[i]) for i in g]))
        s["liquid_size"].append(m.geom_size[g, :2].copy())
        s["liquid_shown"].append(m.geom_rgba[g, 3] > 0)
        s["liquid_ml"].append([c.liquid_ml[v] for v in LIQUIDS])

    def latte_frame(self, sim, t: float) -> None:  # type: ignore[no-untyped-def]
        """``on_frame`` hook of the latte-art simulation (:func:`lattebot.latte.output.pour`): keeps
        every :data:`LATTE_EVERY`-th frame as a JPEG top view of the surface (``t``: pour time, s)."""
        from lattebot.latte import render

        self._latte_calls += 1
        if (self._latte_calls - 1) % LATTE_EVERY:
            return
        from PIL import Image

        # The surface's colour model on the fields averaged down to LATTE_PX (a full render, blurred and
        # resampled, costs ten times as much); rows from +y to -y as in latte.png.
        n = sim.foam.shape[0]
        k = max(n // LATTE_PX, 1)
        m = n // k * k

        def down(a: np.ndarray) -> np.ndarray:
            return a[:m, :m].reshape(m // k, k, m // k, k).mean(axis=(1, 3))

        rgb = render.surface_rgb(down(sim.foam), down(sim.crema), down(sim.milk_fine()))
        img = np.clip(rgb, 0, 255).astype(np.uint8)[::-1]
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, format="JPEG", quality=85)
        self.latte["t"].append(float(t))
        self.latte["radius"].append(float(sim.radius))
        self.latte["jpeg"].append(buf.getvalue())

    # -- the props' shapes
    def _geometry(self) -> dict[str, np.ndarray | list]:
        import mujoco

        m = self.cell.model
        body_index = {int(b): i for i, b in enumerate(self._bodies)}
        rows, verts, faces = [], [], []
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            kind = _GEOM_TYPES.get(int(m.geom_type[g]))
            if b not in body_index or kind is None or m.geom_group[g] > 2:  # group 3+: collision-only
                continue
            rgba = m.geom_rgba[g].copy()
            if m.geom_matid[g] >= 0:
                rgba = m.mat_rgba[m.geom_matid[g]].copy()
            mesh = -1
            if kind == "mesh":
                k = int(m.geom_dataid[g])
                va, vn, fa, fn = m.mesh_vertadr[k], m.mesh_vertnum[k], m.mesh_faceadr[k], m.mesh_facenum[k]
                mesh = len(verts)
                verts.append(m.mesh_vert[va:va + vn].astype(np.float32))
                faces.append(m.mesh_face[fa:fa + fn].astype(np.int32))
            rows.append({"body": body_index[b], "type": kind, "size": m.geom_size[g].tolist(),
                         "pos": m.geom_pos[g].tolist(), "quat": m.geom_quat[g].tolist(), "rgba": rgba.tolist(),
                         "mesh": mesh, "name": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""})
        return {"geoms": rows, "mesh_verts": verts, "mesh_faces": faces}

    # -- after the brew
    def _pour(self, executed: dict | None, t0: float) -> dict[str, np.ndarray]:
        """The executed pour on the job's clock: found by the cup's tilt, which the pour logged at
        each of its setpoints from the same simulation state this recorder saw."""
        if executed is None or len(executed.get("t", ())) == 0:
            return {}
        tilt = np.degrees(np.arccos(np.clip(np.asarray(self.cup_zz), -1.0, 1.0)))
        want = np.asarray(executed["cup_tilt"], dtype=float)
        n = len(want)
        start = None
        for k in np.flatnonzero(np.abs(tilt[:len(tilt) - n + 1] - want[0]) < 1e-9):
            if np.max(np.abs(tilt[k:k + n] - want)) < 1e-9:
                start = int(k)
                break
        if start is None:
            raise RecordingError("the executed pour does not match any stretch of the recorded setpoints")
        dt = 1.0 / SETPOINT_HZ
        pour_t0 = self.setpoint_t[start] - t0
        idx = np.arange(0, n, self.every)
        poured = np.cumsum(np.asarray(executed["flow"], dtype=float)) * dt
        return {"pour_t": pour_t0 + np.asarray(executed["t"], dtype=float)[idx],
                "pour_poured_ml": poured[idx], "pour_planned_ml": np.asarray(executed["target"], dtype=float)[idx],
                "pour_weighed_ml": np.asarray(executed["weighed"], dtype=float)[idx],
                "pour_start_s": np.array(pour_t0)}

    def save(self, out: Path, log, t0: float, executed_pour: dict | None,  # type: ignore[no-untyped-def]
             pour_frame_yaw: float) -> Path:
        """Write ``out/recording.npz``. ``log``: the brew's :class:`~lattebot.sim.brew.JobLog` (its F/T
        readings), ``t0``: the simulation time the brew's clock starts at, ``pour_frame_yaw``: the pour
        frame's turn about world z (rad), the latte frames' x axis."""
        s = {k: np.asarray(v) for k, v in self.samples.items()}
        if len(s["t"]) == 0:
            raise RecordingError("nothing was recorded: the recorder was not among the workcell's observers")
        arrays = log.arrays()
        if len(arrays["t"]) != len(self.setpoint_t):
            raise RecordingError(f"the brew logged {len(arrays['t'])} setpoints but the recorder saw "
                                 f"{len(self.setpoint_t)}: install it before the brew runs")
        pick = np.arange(0, len(self.setpoint_t), self.every)
        out_arrays: dict[str, np.ndarray] = {
            "t": s["t"] - t0, "body_pos": s["pos"].astype(np.float32), "body_quat": s["quat"].astype(np.float32),
            "fingers": s["fingers"].astype(np.float32), "liquid_pos": s["liquid_pos"].astype(np.float32),
            "liquid_quat": s["liquid_quat"].astype(np.float32), "liquid_size": s["liquid_size"].astype(np.float32),
            "liquid_shown": s["liquid_shown"], "liquid_ml": s["liquid_ml"].astype(np.float32),
            "ft_force": arrays["force"][pick].astype(np.float32),
            "ft_torque": arrays["torque"][pick].astype(np.float32),
        }
        out_arrays.update(self._pour(executed_pour, t0))
        if "pour_start_s" in out_arrays and self.latte["t"]:
            jpeg = self.latte["jpeg"]
            out_arrays["latte_t"] = float(out_arrays["pour_start_s"]) + np.asarray(self.latte["t"])
            out_arrays["latte_radius"] = np.asarray(self.latte["radius"])
            out_arrays["latte_jpeg"] = np.frombuffer(b"".join(jpeg), dtype=np.uint8)
            out_arrays["latte_offsets"] = np.cumsum([0] + [len(j) for j in jpeg])
        geo = self.geometry
        for i, (v, f) in enumerate(zip(geo["mesh_verts"], geo["mesh_faces"])):
            out_arrays[f"mesh_{i}_verts"], out_arrays[f"mesh_{i}_faces"] = v, f
        meta = {"format_version": FORMAT_VERSION, "rate_hz": RATE_HZ, "bodies": list(PROP_BODIES),
                "liquids": list(LIQUIDS), "geoms": geo["geoms"],
                "trajectory_offset_s": float(arrays["t"][0] - t0), "pour_frame_yaw": float(pour_frame_yaw),
                "latte_px": LATTE_PX, "units": "m, rad, s, N, N m, ml; world frame = URDF world, quaternions wxyz"}
        out_arrays["meta_json"] = np.array(json.dumps(meta))
        from lattebot import outputs

        path = Path(out) / FILENAME
        with outputs.atomic_path(path) as tmp:  # never a half-written recording under its real name
            np.savez_compressed(tmp, **out_arrays)
        return path

