"""A robot's URDF cleaned by its robot file's rules: what both models are built from.

The cleaned URDF keeps the kinematics, the inertias and the soles; both the placo and the MuJoCo
model come from the same string, so that they agree to round-off (checked by the tests).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from mtof_gym.errors import RobotError
from mtof_gym.robots.spec import RobotSpec, SoleRectangle
from mtof_gym.validation import close_matches

__all__ = ["FootContact", "clean_urdf"]

#: URDF elements that neither model needs (simulator plugins, sensors, drive trains).
_DROPPED = ("gazebo", "sensor", "transmission", "mujoco")


@dataclass(frozen=True)
class FootContact:
    """A foot's rectangular contact patch.

    Attributes:
        frame: contact frame name (bottom centre of the sole, z out of the sole).
        length: patch size along the frame's x axis [m].
        width: patch size along the frame's y axis [m].
    """

    frame: str
    length: float
    width: float


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _floats(text: str | None, n: int = 3) -> np.ndarray:
    return np.array([float(v) for v in (text or " ".join(["0"] * n)).split()])


def _xyz(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _effort_limit(spec: RobotSpec, joint: str, urdf_value: float) -> float:
    for key, value in spec.torque_limits:
        if key in joint:
            return value
    return urdf_value


def _add_contact_frame(root: ET.Element, foot: str, frame: str, xyz: str, rpy: str) -> None:
    ET.SubElement(root, "link", name=frame)
    joint = ET.SubElement(root, "joint", name=f"{frame}_fixed_joint", type="fixed")
    ET.SubElement(joint, "origin", xyz=xyz, rpy=rpy)
    ET.SubElement(joint, "parent", link=foot)
    ET.SubElement(joint, "child", link=frame)


def clean_urdf(spec: RobotSpec, *, keep_visual: bool = False) -> tuple[str, dict[str, FootContact]]:
    """Read a robot's URDF and return a lean copy plus the foot contact patches.

    Removes ``<visual>``, ``<gazebo>``, ``<sensor>``, ``<transmission>`` and ``<mujoco>``
    elements and every collision but the soles (reading the meshes is what makes loading the
    raw URDF slow), replaces effort limits by the file's ``torque_limits``, and adds a fixed contact
    frame per foot at the bottom centre of its sole. A "urdf_box" sole is the foot link's own
    ``<box>`` collision; a rectangle sole replaces the foot link's collisions by a box.

    Args:
        spec: the robot file.
        keep_visual: keep the visual meshes (for rendering only), with ``package://`` paths
            resolved to the folder the file's ``model.urdf`` lies in (``spec.package_root()``).

    Returns:
        The cleaned URDF as a string, and the foot contacts keyed by "left" / "right".

    Raises:
        RobotError: the URDF lacks a foot link, a box sole or a sole orientation frame.
    """
    root_dir = str(spec.package_root())
    root = ET.parse(spec.urdf_path()).getroot()
    for tag in _DROPPED:
        for element in root.findall(tag):
            root.remove(element)
    links = {link.get("name"): link for link in root.findall("link")}
    for side, foot in spec.feet.items():
        if foot.link not in links:
            raise RobotError(
                f"{spec.where}: feet.{side}.link = {foot.link!r} is not a link of the URDF; "
                + close_matches(foot.link, list(links), "links")
            )
    foot_links = {foot.link for foot in spec.feet.values()}
    keep_boxes = spec.sole == "urdf_box"
    if keep_visual:
        # MuJoCo's URDF reader drops visuals unless the URDF itself says otherwise.
        ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", discardvisual="false")
    for name, link in links.items():
        for visual in link.findall("visual"):
            if not keep_visual:
                link.remove(visual)
                continue
            mesh = visual.find("geometry/mesh")
            if mesh is not None:
                filename = mesh.get("filename").replace("package://", root_dir + os.sep)
                mesh.set("filename", filename)
        for collision in link.findall("collision"):
            keep = keep_boxes and name in foot_links and collision.find("geometry/box") is not None
            if not keep:
                link.remove(collision)
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            effort = _effort_limit(spec, joint.get("name"), float(limit.get("effort")))
            limit.set("effort", repr(effort))

    if isinstance(spec.sole, SoleRectangle):
        contacts = _rectangle_soles(spec, spec.sole, root, links)
    else:
        contacts = _box_soles(spec, root, links)
    return ET.tostring(root, encoding="unicode"), contacts


def _box_soles(spec: RobotSpec, root: ET.Element, links: dict) -> dict[str, FootContact]:
    """Contact frames at the bottom face of each foot link's collision box."""
    joints_by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    contacts: dict[str, FootContact] = {}
    for side, foot in spec.feet.items():
        boxes = links[foot.link].findall("collision")
        if len(boxes) != 1:
            raise RobotError(
                f'{spec.where}: feet.sole = "urdf_box": link {foot.link!r} has {len(boxes)} '
                "<box> collisions, expected one (declare a [feet.sole] rectangle instead)"
            )
        box = boxes[0]
        origin = box.find("origin")
        centre = _floats(origin.get("xyz") if origin is not None else None)
        size = _floats(box.find("geometry/box").get("size"))
        rpy_text = "0 0 0"
        if foot.orientation is not None:
            joint = joints_by_child.get(foot.orientation)
            if joint is None or joint.find("parent").get("link") != foot.link:
                raise RobotError(
                    f"{spec.where}: feet.{side}.orientation = {foot.orientation!r} is not a frame "
                    f"fixed to link {foot.link!r}"
                )
            sole_origin = joint.find("origin")
            rpy_text = sole_origin.get("rpy") if sole_origin is not None else rpy_text
        # The sole frame's -z (down) expressed in the foot frame points to the box's bottom face.
        down = _rpy_matrix(_floats(rpy_text)) @ np.array([0.0, 0.0, -1.0])
        bottom = centre + 0.5 * size[2] * down
        _add_contact_frame(root, foot.link, foot.contact_frame, _xyz(bottom), rpy_text)
        # Box axes align with the foot frame; a sole frame rolled by pi about x (the iCub's)
        # keeps x (length) and y (width) along the box's first two sizes.
        contacts[side] = FootContact(foot.contact_frame, float(size[0]), float(size[1]))
    return contacts


def _rectangle_soles(
    spec: RobotSpec, sole: SoleRectangle, root: ET.Element, links: dict
) -> dict[str, FootContact]:
    """One collision box per foot link whose bottom face is the declared sole rectangle."""
    length, width = sole.x[1] - sole.x[0], sole.y[1] - sole.y[0]
    centre = np.array(
        [
            (sole.x[0] + sole.x[1]) / 2.0,
            (sole.y[0] + sole.y[1]) / 2.0,
            sole.bottom + sole.thickness / 2.0,
        ]
    )
    contacts: dict[str, FootContact] = {}
    for side, foot in spec.feet.items():
        collision = ET.SubElement(links[foot.link], "collision")
        ET.SubElement(collision, "origin", xyz=_xyz(centre), rpy="0 0 0")
        geometry = ET.SubElement(collision, "geometry")
        ET.SubElement(geometry, "box", size=_xyz([length, width, sole.thickness]))
        bottom = [centre[0], centre[1], sole.bottom]
        _add_contact_frame(root, foot.link, foot.contact_frame, _xyz(bottom), "0 0 0")
        contacts[side] = FootContact(foot.contact_frame, float(length), float(width))
    return contacts
