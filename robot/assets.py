"""Robot descriptions: find the URDF wherever example-robot-data is installed, and make it PyBullet-ready.

PyBullet strips `package://` from mesh paths and then looks for the rest relative to the URDF file, which
breaks for example-robot-data's layout, and it drops the colours of COLLADA (.dae) meshes. So the first use
of a robot writes a *prepared* URDF into a cache folder: every COLLADA visual is split into one OBJ per
material with that material's colour in the URDF (optionally decimated), every other mesh path is made
absolute, and a two-finger parallel gripper is attached to the flange (the UR10 description has none, and a
pick-and-place demonstration needs a tool): two prismatic fingers (`GRIPPER_JOINTS`), open at 0 (the pose every
robot frame is rendered in), closing towards each other by up to `GRIPPER_TRAVEL` each. The cache is keyed by the
source file and the options, and written atomically, so parallel workers can share it.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# Bump when the prepared URDF changes shape, so stale caches are not reused.
_PREPARE_VERSION = "7"


# The gripper's two prismatic finger joints (left, right) and how far each travels from open (0) to closed: the
# inner faces stand 7.5 cm apart when open, so a 5 cm block fits with 1.25 cm to spare on each side.
GRIPPER_JOINTS = ("finger_left_joint", "finger_right_joint")
GRIPPER_TRAVEL = 0.035  # metres per finger: closed, the faces would meet 0.5 cm past the middle (the grip presses)


@dataclass(frozen=True)
class RobotSpec:
    """What the project needs to know about a robot beyond its URDF."""

    name: str
    urdf: str  # path inside example-robot-data's share folder
    joint_names: tuple[str, ...]
    flange_link: str  # the DH tool frame (UR: tool0)
    gripper_length: float  # tool0 -> fingertip centre (TCP) in metres


ROBOTS: dict[str, RobotSpec] = {
    "ur10": RobotSpec(
        name="ur10",
        urdf="robots/ur_description/urdf/ur10_robot.urdf",
        joint_names=(
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint",
        ),
        flange_link="tool0",
        gripper_length=0.16,
    ),
}


class RobotAssetError(ValueError):
    """A robot name or URDF that cannot be used."""


def robot_spec(name: str) -> RobotSpec:
    if name not in ROBOTS:
        raise RobotAssetError(f"unknown robot '{name}': expected one of {sorted(ROBOTS)}")
    return ROBOTS[name]


def example_robot_data_share() -> Path:
    """The `share/example-robot-data` folder of the installed example-robot-data package."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotAssetError(
            "the package example-robot-data is not installed: run `make install` (it ships the UR10 URDF)"
        ) from exc
    for f in files:
        s = str(f).replace("\\", "/")
        if s.endswith("robots/ur_description/urdf/ur10_robot.urdf"):
            return Path(f.locate()).resolve().parents[3]
    raise RobotAssetError("example-robot-data is installed but its robots/ folder was not found")


def source_urdf(spec: RobotSpec, urdf_path: str | Path | None = None) -> Path:
    path = Path(urdf_path) if urdf_path is not None else example_robot_data_share() / spec.urdf
    if not path.is_file():
        raise RobotAssetError(f"URDF not found: {path}")
    return path.resolve()


def resolve_mesh_path(filename: str, urdf_file: Path) -> Path:
    """Resolve a URDF mesh filename (`package://PKG/rest`, `file://`, relative or absolute) to a file."""
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://") :].partition("/")
        for parent in urdf_file.parents:
            for cand in (parent / pkg / rest, parent / rest):
                if cand.is_file():
                    return cand
        raise RobotAssetError(f"{urdf_file}: mesh '{filename}' not found under any parent folder named '{pkg}'")
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = Path(filename)
    if not path.is_absolute():
        path = urdf_file.parent / path
    if not path.is_file():
        raise RobotAssetError(f"{urdf_file}: mesh '{filename}' not found (looked at {path})")
    return path


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> None:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in normals]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in faces + 1]
    path.write_text("\n".join(lines) + "\n")


def _split_collada(mesh_file: Path, out_dir: Path, stem: str, detail: float) -> list[tuple[Path, tuple]]:
    """One OBJ per material of a COLLADA file; returns [(obj_path, rgba)]. `detail` = fraction of faces kept."""
    import fast_simplification  # asset preparation only, once per cache
    import trimesh  # asset preparation only, once per cache

    scene = trimesh.load(mesh_file, force="scene")
    parts = []
    for i, mesh in enumerate(scene.dump()):
        color = tuple(float(c) / 255.0 for c in mesh.visual.material.main_color) if hasattr(
            mesh.visual, "material"
        ) else (0.7, 0.7, 0.7, 1.0)
        merged = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)  # weld duplicate vertices first
        vertices, faces = np.asarray(merged.vertices), np.asarray(merged.faces)
        # Small parts (caps, labels, the base) are left alone: decimating them saves little and tears them.
        if detail < 1.0 and len(faces) > 2500:
            vertices, faces = fast_simplification.simplify(vertices, faces, target_reduction=1.0 - detail)
        # Split vertices along sharp edges so that caps stay crisp while cylinders are shaded smoothly.
        shaded = trimesh.Trimesh(vertices, faces, process=True).smooth_shaded
        obj = out_dir / f"{stem}_{i}.obj"
        write_obj(obj, np.asarray(shaded.vertices), np.asarray(shaded.faces), np.asarray(shaded.vertex_normals))
        parts.append((obj, color))
    return parts


def _gripper_xml(flange: str, length: float) -> list[ET.Element]:
    """A parallel gripper: a flange adapter and two fingers on prismatic joints (`GRIPPER_JOINTS`, open at 0 and
    closing inwards along the tool's y axis by `GRIPPER_TRAVEL`), ending at a `tcp` frame between the fingertips."""
    dark, alu = "0.15 0.15 0.17 1", "0.72 0.74 0.78 1"
    # PyBullet warns about (and invents) inertia for links without any.
    inertial = ('<inertial><mass value="0.2"/>'
                '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>')

    def finger(side: str, y: float, axis: str) -> str:
        return f"""
      <link name="finger_{side}">{inertial}
        <visual><origin xyz="0 0 0.04"/><geometry><box size="0.03 0.015 0.08"/></geometry>
          <material name="gripper_dark"><color rgba="{dark}"/></material></visual>
        <collision><origin xyz="0 0 0.04"/><geometry><box size="0.03 0.015 0.08"/></geometry></collision>
      </link>
      <joint name="finger_{side}_joint" type="prismatic"><parent link="gripper_body"/><child link="finger_{side}"/>
        <origin xyz="0 {y} {length - 0.08}"/><axis xyz="0 {axis} 0"/>
        <limit lower="0" upper="{GRIPPER_TRAVEL}" effort="100" velocity="0.2"/></joint>"""

    xml = f"""
    <robot>
      <link name="gripper_body">{inertial}
        <visual><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.045" length="0.06"/></geometry>
          <material name="gripper_dark"><color rgba="{dark}"/></material></visual>
        <visual><origin xyz="0 0 0.07"/><geometry><box size="0.05 0.13 0.025"/></geometry>
          <material name="gripper_alu"><color rgba="{alu}"/></material></visual>
        <collision><origin xyz="0 0 0.045"/><geometry><box size="0.09 0.13 0.09"/></geometry></collision>
      </link>
      <joint name="gripper_mount" type="fixed"><parent link="{flange}"/><child link="gripper_body"/>
        <origin xyz="0 0 0"/></joint>{finger("left", 0.045, "-1")}{finger("right", -0.045, "1")}
      <link name="tcp">{inertial}</link>
      <joint name="tcp_fixed" type="fixed"><parent link="{flange}"/><child link="tcp"/>
        <origin xyz="0 0 {length}"/></joint>
    </robot>"""
    return list(ET.fromstring(xml))


def cache_root() -> Path:
    """<H2R_CACHE, else XDG_CACHE_HOME, else ~/.cache>/h2r/robots: a RobotAssetError naming the variable when the
    base is not a folder."""
    var = "H2R_CACHE" if os.environ.get("H2R_CACHE") else ("XDG_CACHE_HOME" if os.environ.get("XDG_CACHE_HOME")
                                                           else None)
    base = Path(os.environ[var]) if var else Path.home() / ".cache"
    probe = base
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise RobotAssetError(f"the h2r cache (prepared robot meshes, the built-in CycleAutoencoder) goes under "
                              f"{base}{f' ({var})' if var else ''}, but {probe} is a file, not a folder; set "
                              "H2R_CACHE to a writable folder")
    return base / "h2r" / "robots"


def _cache_unwritable(where: Path, exc: OSError) -> RobotAssetError:
    return RobotAssetError(f"the h2r cache folder {where} is not writable ({exc.strerror or exc}); set H2R_CACHE to "
                           "a writable folder (it holds the prepared robot meshes and the built-in CycleAutoencoder)")


def build_cached(name: str, key_material: bytes, build) -> Path:
    """Build `name`.urdf once into a cache folder keyed by `key_material`; `build(work, final_dir)` writes it.

    The build happens in a temporary folder renamed into place, so parallel workers can share the cache: the
    first rename wins and the others drop their identical copies.
    """
    key = hashlib.sha256(key_material + f"|{_PREPARE_VERSION}".encode()).hexdigest()[:16]
    out_dir = cache_root() / f"{name}-{key}"
    target = out_dir / f"{name}.urdf"
    if target.is_file():
        return target
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=out_dir.parent))
    except OSError as exc:
        raise _cache_unwritable(out_dir.parent, exc) from exc

    # 3 s for the UR10 and 0.5 s for the human on one core: once per machine, said so that the wait is explained.
    print(f"preparing the {name} meshes for PyBullet once (a few seconds; cached in {out_dir.parent})",
          file=sys.stderr)

    try:
        build(work, out_dir)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    try:
        os.rename(work, out_dir)
    except OSError:
        shutil.rmtree(work, ignore_errors=True)
    if not target.is_file():
        raise RobotAssetError(f"could not prepare the URDF of '{name}' in {out_dir}")
    return target


def parse_urdf(src: Path, text: bytes) -> ET.Element:
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotAssetError(f"{src}: not a readable URDF: {exc}") from exc


def prepare_urdf(spec: RobotSpec, mesh_detail: float = 1.0, urdf_path: str | Path | None = None) -> Path:
    """Return the path of a PyBullet-ready URDF for `spec` (built once, then cached)."""
    if not 0.0 < mesh_detail <= 1.0:
        raise RobotAssetError(f"mesh_detail must be in (0, 1], found {mesh_detail}")
    src = source_urdf(spec, urdf_path)
    text = src.read_bytes()
    root = parse_urdf(src, text)
    link_names = {link.get("name") for link in root.iter("link")}
    if spec.flange_link not in link_names:
        raise RobotAssetError(f"{src}: expected a link named '{spec.flange_link}' (the tool flange); not found")
    joint_names = {j.get("name") for j in root.iter("joint")}
    missing = [j for j in spec.joint_names if j not in joint_names]
    if missing:
        raise RobotAssetError(f"{src}: joints {missing} of robot '{spec.name}' are not in this URDF")

    def build(work: Path, out_dir: Path) -> None:
        for link in root.iter("link"):
            for tag in ("collision", "visual"):
                for n, elem in enumerate(list(link.findall(tag))):
                    mesh = elem.find("geometry/mesh")
                    if mesh is None:
                        continue
                    mesh_file = resolve_mesh_path(mesh.get("filename", ""), src)
                    if tag == "visual" and mesh_file.suffix.lower() == ".dae":
                        parts = _split_collada(mesh_file, work, f"{link.get('name')}_{n}", mesh_detail)
                        index = list(link).index(elem)
                        link.remove(elem)
                        for k, (obj, rgba) in enumerate(parts):
                            vis = ET.Element("visual")
                            if elem.find("origin") is not None:
                                vis.append(elem.find("origin"))
                            geom = ET.SubElement(vis, "geometry")
                            ET.SubElement(geom, "mesh", {"filename": str(out_dir / obj.name), **(
                                {"scale": mesh.get("scale")} if mesh.get("scale") else {})})
                            mat = ET.SubElement(vis, "material", {"name": f"{link.get('name')}_{n}_{k}"})
                            ET.SubElement(mat, "color", {"rgba": " ".join(f"{c:.4f}" for c in rgba)})
                            link.insert(index + k, vis)
                    else:
                        mesh.set("filename", str(mesh_file))
        for elem in _gripper_xml(spec.flange_link, spec.gripper_length):
            root.append(elem)
        (work / f"{spec.name}.urdf").write_bytes(ET.tostring(root))

    return build_cached(spec.name, text + f"|{mesh_detail}|{src}".encode(), build)
