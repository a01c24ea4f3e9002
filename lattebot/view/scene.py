"""The replay's 3-D scene in viser: YuMi from the project's URDF, the props from the recording.

The robot is the rtb-data URDF loaded by yourdfpy (:func:`yumi_urdf`) with ABB's two controller
link dimensions swapped in, as the MuJoCo workcell and the kinematics use (``model="abb"``), and its
grippers; by default with the URDF's coarse meshes (the ones the brew's simulation shows, 106 k
triangles; the fine visual meshes have 1.2 M and take much longer to load in a browser).
The props (table, cup, pitcher, espresso machine, serving spot) are the workcell's own shapes and
poses from ``recording.npz``; the liquids are discs and columns sized as recorded, and the latte
forming during the pour is the latte-art simulation's top view on the cup's surface.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from lattebot.view.replay import Replay, decode_jpeg

#: Colours (0-255): the robot as the MuJoCo workcell draws it.
ROBOT_RGB = (160, 160, 166)
LIQUID_RGB = {"cup": (115, 69, 31), "pitcher": (247, 245, 237)}


@functools.lru_cache(maxsize=2)
def yumi_urdf(fine: bool = False):  # type: ignore[no-untyped-def]
    """The YuMi URDF (rtb-data, read in site-packages) as a yourdfpy model with ABB's dimensions."""
    import yourdfpy

    from lattebot.robot.description import default_urdf_path, load_description

    path = default_urdf_path()
    with warnings.catch_warnings():  # yourdfpy 0.0.60 calls a trimesh API that trimesh 4.5+ deprecates
        warnings.simplefilter("ignore", DeprecationWarning)
        urdf = yourdfpy.URDF.load(path, build_scene_graph=fine, load_meshes=fine,
                                  build_collision_scene_graph=not fine, load_collision_meshes=not fine,
                                  filename_handler=functools.partial(yourdfpy.filename_handler_magic, dir=path.parent))
    desc = load_description()
    for side in ("left", "right"):
        for j in desc.arm(side, "abb").joints:  # the two ABB link dimensions (robot/description.py)
            urdf.joint_map[j.name].origin = j.origin.copy()
    return urdf


def _wxyz(R: np.ndarray) -> np.ndarray:
    from viser import transforms as tf

    return tf.SO3.from_matrix(R).wxyz


def _matrix(wxyz: np.ndarray) -> np.ndarray:
    from viser import transforms as tf

    return tf.SO3(np.asarray(wxyz, dtype=float)).as_matrix()


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rgb(rgba) -> tuple[int, int, int]:  # type: ignore[no-untyped-def]
    return tuple(int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba[:3])  # type: ignore[return-value]


def latte_rgba(jpeg: bytes) -> np.ndarray:
    """A latte frame as RGBA: transparent outside the surface's circle, rows flipped so that the
    image's x and y are the pour frame's (viser draws an image's first row at local -y)."""
    rgb = decode_jpeg(jpeg)
    n = rgb.shape[0]
    yy, xx = np.mgrid[0:n, 0:n]
    r = np.hypot(xx - (n - 1) / 2, yy - (n - 1) / 2) / (n / 2)
    alpha = (np.clip((1.0 - r) * n / 2, 0, 1) * 255).astype(np.uint8)
    return np.dstack([rgb[..., :3], alpha])[::-1].copy()


class ReplayScene:
    """The scene nodes and :meth:`show` to put everything where it was at a time."""

    def __init__(self, server, replay: Replay, fine_meshes: bool = False) -> None:  # type: ignore[no-untyped-def]
        from viser.extras import ViserUrdf

        self.server, self.replay = server, replay
        sc = server.scene
        sc.set_up_direction("+z")
        # Shadows cost a software renderer (a browser without a GPU) seconds per frame.
        sc.configure_default_lights(cast_shadow=False)
        cam = server.initial_camera  # in front, right of the robot: the pour clear of the machine
        cam.position, cam.look_at, cam.up = (1.0, -0.55, 0.55), (0.35, 0.0, 0.12), (0.0, 0.0, 1.0)
        sc.add_grid("/floor", width=3.0, height=3.0, cell_size=0.1, position=(0.3, 0.0, -0.75))
        sc.add_frame("/yumi", show_axes=False)
        self.robot = ViserUrdf(server, yumi_urdf(fine_meshes), root_node_name="/yumi", load_meshes=fine_meshes,
                               load_collision_meshes=not fine_meshes,
                               collision_mesh_color_override=None if fine_meshes else ROBOT_RGB)
        names = self.robot.get_actuated_joint_names()
        col = {n: i for i, n in enumerate(replay.joint_names)}
        self._arm_cols = np.array([col.get(n, -1) for n in names])
        self._finger_slot = {side: names.index(f"gripper_{side[0]}_joint") for side in ("left", "right")}
        self.rec = replay.recording
        self._props: list = []
        self._liquids: list = []
        self._latte = None
        self._latte_shown = -1
        if self.rec is not None:
            self._build_props()

    # -- construction
    def _build_props(self) -> None:
        rec, sc = self.rec, self.server.scene
        meta = rec.meta
        for name in meta["bodies"]:
            self._props.append(sc.add_frame(f"/props/{name}", show_axes=False))
        for i, g in enumerate(meta["geoms"]):
            parent = f"/props/{meta['bodies'][g['body']]}"
            node = f"{parent}/{g['name'] or f'geom_{i}'}"
            kw = dict(position=tuple(g["pos"]), wxyz=tuple(g["quat"]), color=_rgb(g["rgba"]))
            if g["rgba"][3] < 1.0:
                kw["opacity"] = float(g["rgba"][3])
            size = g["size"]
            if g["type"] == "box":
                sc.add_box(node, dimensions=tuple(2 * np.asarray(size)), **kw)
            elif g["type"] == "cylinder":
                sc.add_cylinder(node, radius=size[0], height=2 * size[1], radial_segments=32, **kw)
            elif g["type"] == "sphere":
                sc.add_icosphere(node, radius=size[0], **kw)
            elif g["type"] == "mesh":
                sc.add_mesh_simple(node, rec[f"mesh_{g['mesh']}_verts"], rec[f"mesh_{g['mesh']}_faces"], **kw)
        for v in meta["liquids"]:
            self._liquids.append(sc.add_cylinder(f"/liquids/{v}", radius=1.0, height=1.0, radial_segments=48,
                                                 color=LIQUID_RGB.get(v, (200, 200, 200)), visible=False))
        if rec.has("latte_t"):
            # The latte sim's frame is the pour frame (turned frame_yaw about world z); once poured,
            # the picture turns with the cup: its turn in the cup's frame, from the cup at the pour's end.
            k = self._sample(float(rec["latte_t"][-1]))
            R_cup = _matrix(rec["body_quat"][k, self._body("cup")])
            self._latte_in_cup = R_cup.T @ _rot_z(float(meta["pour_frame_yaw"]))
            self._latte = sc.add_image("/latte", latte_rgba(rec.latte_jpeg(0)), render_width=1.0, render_height=1.0,
                                       cast_shadow=False, receive_shadow=False, visible=False)

    def _body(self, name: str) -> int:
        return self.rec.meta["bodies"].index(name)

    def _sample(self, t: float) -> int:
        """The recording's sample at or before ``t``."""
        ts = self.rec["t"]
        return int(np.clip(np.searchsorted(ts, t + 1e-9) - 1, 0, len(ts) - 1))

    # -- the state at a time
    def show(self, t: float) -> None:
        """Everything as it was at ``t`` (s, report clock)."""
        rp = self.replay
        i = rp.index(t)
        cfg = np.zeros(len(self._arm_cols))
        ok = self._arm_cols >= 0
        cfg[ok] = rp.q[i, self._arm_cols[ok]]
        if self.rec is not None:
            k = self._sample(t)
            fingers = self.rec["fingers"][k]
        else:
            k, fingers = -1, rp.gripper[i]
        for j, side in enumerate(("left", "right")):
            cfg[self._finger_slot[side]] = float(fingers[j])
        with self.server.atomic():
            self.robot.update_cfg(cfg)
            if self.rec is not None:
                self._show_props(k, t)

    def _show_props(self, k: int, t: float) -> None:
        rec = self.rec
        for b, node in enumerate(self._props):
            node.position = rec["body_pos"][k, b]
            node.wxyz = rec["body_quat"][k, b]
        for v, node in enumerate(self._liquids):
            shown = bool(rec["liquid_shown"][k, v])
            node.visible = shown
            if shown:
                r, hh = rec["liquid_size"][k, v]
                node.position = rec["liquid_pos"][k, v]
                node.wxyz = rec["liquid_quat"][k, v]
                node.scale = (float(r), float(r), float(2 * hh))
        if self._latte is None:
            return
        lt = rec["latte_t"]
        f = int(np.searchsorted(lt, t + 1e-9) - 1)
        if f < 0 or not rec["liquid_shown"][k, 0]:
            self._latte.visible = False
            return
        if f != self._latte_shown:
            self._latte.image = latte_rgba(rec.latte_jpeg(f))
            d = 2.0 * float(rec["latte_radius"][f])
            self._latte.scale = (d, d, 1.0)
            self._latte_shown = f
        R_cup = _matrix(rec["body_quat"][k, self._body("cup")])
        R_liq = _matrix(rec["liquid_quat"][k, 0])
        hh = float(rec["liquid_size"][k, 0, 1])
        self._latte.position = rec["liquid_pos"][k, 0] + R_liq @ np.array([0.0, 0.0, hh + 0.0004])
        self._latte.wxyz = _wxyz(R_cup @ self._latte_in_cup)
        self._latte.visible = True

    def cup_position(self, t: float) -> np.ndarray | None:
        """The cup's surface centre at ``t`` (m, world), for a camera to look at."""
        if self.rec is None:
            return None
        k = self._sample(t)
        return np.asarray(self.rec["liquid_pos"][k, 0], dtype=float)
