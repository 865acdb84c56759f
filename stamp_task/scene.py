"""The stamp scene: head camera, desk, paper, desk marker, hand marker board, stamp and a ChArUco jig.

`StampScene(config).extend` is passed to `olfc.sim.SimulatedArm(extend=...)`: it adds the scene to
the true-body MjSpec before compiling. Everything attached to the arm is massless (mass = 0 geoms on
bodies whose inertia the design sets explicitly), so the arm's physics is unchanged; the one exception is the
optional self-aligning face plate (`stamp_gimbal_stiffness`: 5 g on two passive spring hinges). Only the stamp
face (a grid of small spheres, hidden group 3) collides, with the desk and the paper.

Frames: torso frame = world frame at the shoulder centre, x forward, y left, z up. Units: m, rad.
Marker frames follow OpenCV: origin at the marker centre, x right, y up in the marker image, z out of
the marker. The hand board frame: origin at the board centre on its surface, z out of the back of the
hand (hand +x), x along hand +y, y along hand +z. The ChArUco frame follows OpenCV's board frame:
origin at the top-left outer chessboard corner, x right, y down, z into the board.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import mujoco
import numpy as np

from calibration.transforms import look_at_rotation, quaternion_wxyz

__all__ = [
    "CAMERA_NAME",
    "CHARUCO_BODY",
    "HAND_BOARD_NAME",
    "R_HAND_BOARD",
    "SceneConfig",
    "StampScene",
    "aruco_dictionary",
]

CAMERA_NAME = "head_camera"
HAND_BOARD_NAME = "hand_board"
CHARUCO_BODY = "charuco_jig"
DESK_MARKER_SITE = "desk_marker_frame"

#: Rotation of the hand board frame in the hand frame: board x = hand y, board y = hand z, board z = hand x.
R_HAND_BOARD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
# A MuJoCo box shows its texture unmirrored only on its +z face (image right = +x, image up = +y).
_R_CHARUCO_GEOM = np.diag([1.0, -1.0, -1.0])  # OpenCV ChArUco frame in the textured box's frame
_HALF_THICK = 0.0005  # half thickness of marker plates [m]
# Half thickness of the hand board's printed markers [m]: flush with the board like ink or a label. Plates of
# `_HALF_THICK` would stand out of the board and show black side walls when seen obliquely: their detected
# corners then sit off the board plane that the calibration and the estimator model (about 0.3 px larger markers,
# 0.25 px shifted, at 1280x960).
_PRINT_HALF_THICK = 0.00001
_PARKED = np.array([-3.0, 0.0, 0.0])  # ChArUco jig out of view (behind the camera) [m]


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """An OpenCV predefined ArUco dictionary by name (e.g. "DICT_4X4_50")."""
    code = getattr(cv2.aruco, name, None)
    if not isinstance(code, int) or not name.startswith("DICT_"):
        raise ValueError(f"unknown ArUco dictionary {name!r} (expected e.g. 'DICT_4X4_50')")
    return cv2.aruco.getPredefinedDictionary(code)


@dataclass(frozen=True)
class SceneConfig:
    """Layout of the stamp scene (torso frame, m and deg as named). Defaults: docs/stamp_task.md.

    Camera: `camera_pos`, `camera_target` [m], vertical field of view `fovy_deg` [deg]; the offscreen
    framebuffer is sized to `width` x `height` [px] (the largest render the model allows).
    Desk: top at `desk_top_z`, front edge at `desk_front_x` [m]; A5 paper centred on `paper_center`. The desk is
    60 mm higher than a desk at −0.36 m: there the press pose lies at the edge of the vertical-stamp workspace
    (5-constraint Jacobian condition number 24 at the paper and 36 10 mm below it, 5.4° of joint motion per 10 mm of
    descent, a 3° tilt one way out of reach), so every model error became a large slide; at −0.30 m the condition
    number is 11–12, 2.7° per 10 mm, and every ±3° tilt is reachable.
    Markers: `dictionary`; desk marker `desk_marker_id` of side `desk_marker_size` at `desk_marker_xy`;
    hand board ids `hand_board_ids` (top-left, top-right, bottom-left, bottom-right) of side
    `hand_marker_size` with `hand_marker_gap` between them. `show_hand_board=False` hides the board.
    Stamp: cylinder `stamp_radius`, `stamp_length` [m] across the forearm on the palm side. The face is fixed to
    the hand unless `stamp_gimbal_stiffness` [N·m/rad] is set: then it is a light plate on two spring hinges
    (hand y and z, ±`stamp_gimbal_range_deg`) `stamp_gimbal_height` [m] above the face centre, which lets it lie
    flat on the paper when the wristless arm arrives tilted.
    ChArUco jig (`charuco=True`): a mocap board for calibration, `charuco_squares` (x, y) of
    `charuco_square` with markers `charuco_marker` [m] from `charuco_dictionary`.
    """

    width: int = 1280
    height: int = 960
    camera_pos: tuple[float, float, float] = (0.08, -0.10, 0.40)
    camera_target: tuple[float, float, float] = (0.25, 0.12, -0.12)
    fovy_deg: float = 70.0
    desk_top_z: float = -0.30
    desk_front_x: float = 0.12
    desk_size: tuple[float, float] = (0.60, 1.00)
    paper_center: tuple[float, float] = (0.26, 0.0)
    paper_size: tuple[float, float] = (0.148, 0.210)
    dictionary: str = "DICT_4X4_50"
    desk_marker_id: int = 0
    desk_marker_size: float = 0.05
    desk_marker_xy: tuple[float, float] = (0.31, 0.0)
    hand_board_ids: tuple[int, int, int, int] = (1, 2, 3, 4)
    hand_marker_size: float = 0.035
    hand_marker_gap: float = 0.006
    show_hand_board: bool = True
    board_standoff: float = 0.045
    board_shift: float = 0.015
    offsamples: int = 0
    stamp_radius: float = 0.015
    stamp_length: float = 0.08
    stamp_sphere_pitch: float = 0.003
    stamp_gimbal_stiffness: float | None = None
    stamp_gimbal_range_deg: float = 20.0
    stamp_gimbal_height: float = 0.005
    charuco: bool = False
    charuco_squares: tuple[int, int] = (8, 6)
    charuco_square: float = 0.05
    charuco_marker: float = 0.038
    charuco_dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"render size must be at least 16x16 px, got {self.width}x{self.height}")
        if not 1.0 < self.fovy_deg < 170.0:
            raise ValueError(f"fovy_deg must be in (1, 170), got {self.fovy_deg}")
        if len(set(self.hand_board_ids)) != 4 or self.desk_marker_id in self.hand_board_ids:
            raise ValueError(
                f"hand_board_ids must be 4 distinct ids other than the desk marker, got {self.hand_board_ids}"
            )
        aruco_dictionary(self.dictionary)
        aruco_dictionary(self.charuco_dictionary)
        k = self.stamp_gimbal_stiffness
        if k is not None and not (
            np.isfinite(k) and k > 0 and 0 < self.stamp_gimbal_range_deg < 90 and self.stamp_gimbal_height >= 0
        ):
            raise ValueError(
                "the stamp gimbal needs stiffness > 0 N·m/rad, a range in (0, 90) deg and a height >= 0 m, got "
                f"{k}, {self.stamp_gimbal_range_deg}, {self.stamp_gimbal_height}"
            )

    def desk_shifted(self, dx_m: float) -> SceneConfig:
        """This scene with the desk marker and the paper moved by `dx_m` [m] along body x (`--marker-offset-mm`)."""
        return replace(
            self,
            desk_marker_xy=(self.desk_marker_xy[0] + dx_m, self.desk_marker_xy[1]),
            paper_center=(self.paper_center[0] + dx_m, self.paper_center[1]),
        )

    @property
    def hand_marker_centers(self) -> np.ndarray:
        """Marker centres in the hand board frame [m], (4, 2), in `hand_board_ids` order."""
        d = (self.hand_marker_size + self.hand_marker_gap) / 2.0
        return np.array([[-d, d], [d, d], [-d, -d], [d, -d]])

    @property
    def T_hand_board(self) -> np.ndarray:
        """Design pose (4, 4) of the hand board frame in the hand body frame (truth in simulation)."""
        T = np.eye(4)
        T[:3, :3] = R_HAND_BOARD
        T[:3, 3] = [self.board_standoff, 0.0, -0.03 - self.board_shift]
        return T

    @property
    def stamp_face_center_hand(self) -> np.ndarray:
        """Stamp face centre in the hand frame [m], (3,): the palm (hand -x) side, stamp axis along hand x."""
        return np.array([-0.02 - self.stamp_length, 0.0, -0.03])


class StampScene:
    """Builds the stamp scene into a MjSpec (`extend`) and poses the ChArUco jig in a compiled model."""

    def __init__(self, config: SceneConfig | None = None) -> None:
        self.config = config or SceneConfig()

    def __repr__(self) -> str:
        c = self.config
        return f"StampScene({c.width}x{c.height}, charuco={c.charuco}, show_hand_board={c.show_hand_board})"

    # ------------------------------------------------------------------------------- build
    def extend(self, spec: mujoco.MjSpec) -> None:
        """Add camera, lights, desk, paper, markers, stamp (and the ChArUco jig) to `spec`."""
        c = self.config
        spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), c.width)
        spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), c.height)
        spec.visual.quality.shadowsize = 0
        spec.visual.quality.offsamples = c.offsamples
        spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
        spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
        torso = spec.body("torso")
        torso.add_camera(
            name=CAMERA_NAME,
            pos=list(c.camera_pos),
            quat=list(quaternion_wxyz(look_at_rotation(np.array(c.camera_pos), np.array(c.camera_target)))),
            fovy=c.fovy_deg,
        )
        for pos in ([0.6, -0.4, 1.2], [0.2, 0.6, 1.0]):
            spec.worldbody.add_light(
                pos=pos, dir=list(-np.asarray(pos) / np.linalg.norm(pos)), castshadow=False, diffuse=[0.4, 0.4, 0.4]
            )
        self._add_desk(spec)
        self._add_hand(spec)
        if c.charuco:
            self._add_charuco(spec)

    def _marker_material(
        self, spec: mujoco.MjSpec, name: str, marker_id: int, dictionary: str, border: bool = True
    ) -> float:
        """Add texture + material `name` for one marker (with a one-module white border if `border`);
        returns the plate's half side per marker side."""
        px = 20  # pixels per module
        dic = aruco_dictionary(dictionary)
        modules = dic.markerSize + 2
        img = cv2.aruco.generateImageMarker(dic, marker_id, modules * px)
        if not border:
            self._add_image_material(spec, name, img)
            return 0.5
        img = cv2.copyMakeBorder(img, px, px, px, px, cv2.BORDER_CONSTANT, value=255)
        self._add_image_material(spec, name, img)
        return (modules + 2) / modules / 2.0

    @staticmethod
    def _add_image_material(spec: mujoco.MjSpec, name: str, gray: np.ndarray) -> None:
        rgb = np.repeat(gray[:, :, None], 3, axis=2)
        tex = spec.add_texture(
            name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=rgb.shape[1], height=rgb.shape[0], nchannel=3
        )
        tex.data = np.ascontiguousarray(rgb).tobytes()
        mat = spec.add_material(name=name, texrepeat=[1, 1], texuniform=False, specular=0.0, shininess=0.0)
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name

    def _add_desk(self, spec: mujoco.MjSpec) -> None:
        c = self.config
        dx, dy = c.desk_size
        top = c.desk_top_z
        spec.worldbody.add_geom(
            name="desk",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[dx / 2, dy / 2, 0.02],
            pos=[c.desk_front_x + dx / 2, 0.0, top - 0.02],
            rgba=[0.55, 0.42, 0.30, 1],
            contype=1,
            conaffinity=0,
        )
        spec.worldbody.add_geom(
            name="paper",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[c.paper_size[0] / 2, c.paper_size[1] / 2, 0.00025],
            pos=[c.paper_center[0], c.paper_center[1], top + 0.00025],
            rgba=[0.97, 0.97, 0.95, 1],
            contype=1,
            conaffinity=0,
        )
        half = self._marker_material(spec, "desk_marker", c.desk_marker_id, c.dictionary) * c.desk_marker_size
        z = top + 0.0005 + _HALF_THICK
        spec.worldbody.add_geom(
            name="desk_marker",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half, half, _HALF_THICK],
            pos=[c.desk_marker_xy[0], c.desk_marker_xy[1], z],
            material="desk_marker",
            contype=0,
            conaffinity=0,
        )
        spec.worldbody.add_site(name=DESK_MARKER_SITE, pos=[c.desk_marker_xy[0], c.desk_marker_xy[1], z + _HALF_THICK])

    def _face_mount(self, spec: mujoco.MjSpec, hand, face_center_hand: np.ndarray):
        """The body that carries the stamp face and the face centre [m] in its frame: the hand itself, or with
        `stamp_gimbal_stiffness` a light plate on two spring hinges (hand y and z) `stamp_gimbal_height` above the
        face centre, like the foam cushion of a rubber stamp or a compliant grip."""
        c = self.config
        if c.stamp_gimbal_stiffness is None:
            return hand, face_center_hand
        pivot = face_center_hand + np.array([c.stamp_gimbal_height, 0.0, 0.0])
        plate = hand.add_body(
            name="stamp_face_plate",
            pos=list(pivot),
            mass=0.005,
            ipos=[-c.stamp_gimbal_height, 0.0, 0.0],  # centre of mass at the face centre
            inertia=[1e-7, 1e-7, 1e-7],
            explicitinertial=True,
        )
        armature = 1e-4
        # joint ranges are in the spec's angle unit (the arm's MJCF compiles in degrees)
        limit = c.stamp_gimbal_range_deg if spec.compiler.degree else np.deg2rad(c.stamp_gimbal_range_deg)
        for axis_name, axis in (("y", [0.0, 1.0, 0.0]), ("z", [0.0, 0.0, 1.0])):
            plate.add_joint(
                name=f"stamp_gimbal_{axis_name}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=axis,
                stiffness=c.stamp_gimbal_stiffness,
                damping=2.0 * np.sqrt(c.stamp_gimbal_stiffness * armature),
                armature=armature,
                limited=True,
                range=[-limit, limit],
            )
        return plate, face_center_hand - pivot

    def _add_hand(self, spec: mujoco.MjSpec) -> None:
        c = self.config
        hand = spec.body("hand")
        massless = {"mass": 0.0, "contype": 0, "conaffinity": 0}
        # Stamp: a handle cylinder across the forearm (hand x axis) on the palm side (hand -x).
        hand.add_geom(
            name="stamp_body",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[c.stamp_radius, c.stamp_length / 2, 0],
            pos=[-0.02 - c.stamp_length / 2, 0.0, -0.03],
            quat=list(quaternion_wxyz(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))),
            rgba=[0.15, 0.15, 0.55, 1],
            **massless,
        )
        face_parent, fc = self._face_mount(spec, hand, np.asarray(c.stamp_face_center_hand, float))
        face_parent.add_site(name="stamp_face", pos=list(fc))
        # Stamp face: a grid of small spheres (hidden group 3), the only arm geoms that collide.
        r_s = 0.001
        n = int(np.floor(c.stamp_radius / c.stamp_sphere_pitch))
        for i in range(-n, n + 1):
            for j in range(-n, n + 1):
                u, v = i * c.stamp_sphere_pitch, j * c.stamp_sphere_pitch
                if u * u + v * v > (c.stamp_radius - r_s) ** 2:
                    continue
                face_parent.add_geom(
                    name=f"stamp_face_{i + n}_{j + n}",
                    type=mujoco.mjtGeom.mjGEOM_SPHERE,
                    size=[r_s, 0, 0],
                    pos=[fc[0] + r_s, fc[1] + u, fc[2] + v],
                    group=3,
                    mass=0.0,
                    contype=0,
                    conaffinity=1,
                    condim=3,
                    friction=[0.8, 0.005, 0.0001],
                    solref=[0.004, 1.0],
                    solimp=[0.95, 0.99, 0.001, 0.5, 2.0],
                    rgba=[0.1, 0.1, 0.1, 1],
                )
        if not c.show_hand_board:
            return
        T = c.T_hand_board
        hand.add_geom(  # the mount: a grey block from the back of the hand up to the board
            name="hand_board_mount",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(T[0, 3] - 0.02) / 2 - _HALF_THICK - _PRINT_HALF_THICK, 0.03, 0.03],
            pos=[(T[0, 3] + 0.02) / 2 - _HALF_THICK - _PRINT_HALF_THICK, 0.0, T[2, 3]],
            rgba=[0.4, 0.4, 0.4, 1],
            **massless,
        )
        R_hand_geom = T[:3, :3]  # marker plate +z face = board surface, plate axes = board axes
        # One white backing plate (markers' white surround), the black markers printed on it: plates with their
        # own white borders would overlap their neighbours and hide the inner marker edges.
        extent = float(np.abs(c.hand_marker_centers).max()) + c.hand_marker_size / 2.0 + c.hand_marker_size / 6.0
        hand.add_geom(
            name="hand_board_backing",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[extent, extent, _HALF_THICK],
            pos=list(T[:3, 3] + R_hand_geom @ np.array([0.0, 0.0, -_HALF_THICK - 2 * _PRINT_HALF_THICK])),
            quat=list(quaternion_wxyz(R_hand_geom)),
            rgba=[1, 1, 1, 1],
            **massless,
        )
        for marker_id, (u, v) in zip(c.hand_board_ids, c.hand_marker_centers, strict=True):
            name = f"hand_marker_{marker_id}"
            half = self._marker_material(spec, name, marker_id, c.dictionary, border=False) * c.hand_marker_size
            center = T[:3, 3] + R_hand_geom @ np.array([u, v, -_PRINT_HALF_THICK])
            hand.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[half, half, _PRINT_HALF_THICK],
                pos=list(center),
                quat=list(quaternion_wxyz(R_hand_geom)),
                material=name,
                **massless,
            )
        hand.add_site(name=HAND_BOARD_NAME, pos=list(T[:3, 3]), quat=list(quaternion_wxyz(T[:3, :3])))

    def _add_charuco(self, spec: mujoco.MjSpec) -> None:
        c = self.config
        board = cv2.aruco.CharucoBoard(
            c.charuco_squares, c.charuco_square, c.charuco_marker, aruco_dictionary(c.charuco_dictionary)
        )
        sx, sy = c.charuco_squares[0] * c.charuco_square, c.charuco_squares[1] * c.charuco_square
        ppm = 4000  # texture pixels per metre
        img = board.generateImage((int(sx * ppm), int(sy * ppm)), marginSize=0, borderBits=1)
        self._add_image_material(spec, "charuco", img)
        body = spec.worldbody.add_body(name=CHARUCO_BODY, mocap=True, pos=list(_PARKED))
        # A white margin around the board (behind it), then the textured board on top.
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[sx / 2 + 0.02, sy / 2 + 0.02, _HALF_THICK],
            pos=[sx / 2, sy / 2, 3 * _HALF_THICK],
            rgba=[1, 1, 1, 1],
            contype=0,
            conaffinity=0,
        )
        # Body frame = OpenCV ChArUco frame; the box's +z face (towards the camera) is the board surface.
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[sx / 2, sy / 2, _HALF_THICK],
            pos=[sx / 2, sy / 2, _HALF_THICK],
            quat=list(quaternion_wxyz(_R_CHARUCO_GEOM)),
            material="charuco",
            contype=0,
            conaffinity=0,
        )

    # ------------------------------------------------------------------------------- use
    def set_charuco_pose(self, model: mujoco.MjModel, data: mujoco.MjData, T_world_charuco: np.ndarray | None) -> None:
        """Place the ChArUco jig at `T_world_charuco` (4, 4; None parks it out of view) and update kinematics."""
        body = model.body(CHARUCO_BODY)
        mocap = int(model.body_mocapid[body.id])
        if T_world_charuco is None:
            data.mocap_pos[mocap] = _PARKED
            data.mocap_quat[mocap] = [1, 0, 0, 0]
        else:
            data.mocap_pos[mocap] = T_world_charuco[:3, 3]
            data.mocap_quat[mocap] = quaternion_wxyz(T_world_charuco[:3, :3])
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
