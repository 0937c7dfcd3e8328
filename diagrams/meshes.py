"""A URDF's meshes in formats Drake reads: converted once, cached outside the checkout.

Drake 1.51 puts .obj, .gltf and .vtk meshes into a SceneGraph; the UR5's and the
Panda's URDFs (example-robot-data) name STL and COLLADA (.dae) files, and a
SceneGraph refuses them ("MakeConvexHull only applies to .obj, .vtk, and .gltf"), so
``--animate`` could not show those arms. ``drake_ready_urdf`` rewrites a URDF's text
for Drake: every ``<mesh filename>`` is resolved (``package://`` through the parser's
package map, ``file://``, relative or absolute paths); a format Drake reads is kept
(as an absolute ``file://`` URI, which a URDF given as a string needs); any other is
converted with trimesh (COLLADA through pycollada; the ``robots`` extra installs
both): a visual mesh to glTF with its buffers embedded (it keeps each part's colour),
a collision mesh to OBJ (one part per material, with its .mtl, so the parts keep their
colours too).

Three things the conversion gets right (each was seen wrong):

- glTF is y-up, and Drake turns a glTF's +y into its +z when it loads one; the
  meshes here are z-up, so the scene is turned by -90 degrees about x before export
  (else the links are scattered);
- glTF's ``baseColorFactor`` is linear, COLLADA's colours are sRGB: converted
  (else they look washed out);
- an OBJ merged into one mesh loses the parts' colours: it is written per part.

The cache is ``$XDG_CACHE_HOME/freeswing/meshes`` (``~/.cache/freeswing/meshes``
without it): one folder per (SHA-256 of the source file, target format, converter
version), written to a temporary folder and published by one atomic rename, so
concurrent runs and killed ones never leave half a file. A cached conversion costs
the hash of its source (0.01 s for the UR5's meshes; converting them took 0.7 s).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import Literal
from urllib.parse import unquote, urlparse

from pydrake.multibody.parsing import PackageMap

from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

# Bumped when the conversion changes, so old cache entries are not used.
CONVERTER_VERSION = "3"
# Mesh formats a Drake 1.51 SceneGraph reads.
DRAKE_READS = (".obj", ".gltf", ".vtk")
# What the meshes of each role are converted to.
TARGET_FORMAT = {"visual": ".gltf", "collision": ".obj"}


def cache_root() -> Path:
    """Where converted meshes are kept: $XDG_CACHE_HOME/freeswing/meshes."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "freeswing" / "meshes"


def _srgb_to_linear(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _trimesh():
    try:
        import collada  # noqa: F401  (trimesh reads COLLADA through it)
        import trimesh
    except ImportError as error:
        raise FreeswingError(
            f"showing this model's meshes needs {error.name}, which is not installed "
            "(pip install 'freeswing[robots]' installs trimesh and pycollada)"
        ) from None
    return trimesh


def _export(source: Path, target: str, folder: Path) -> None:
    """Writes ``source`` converted to ``target`` (.gltf or .obj) into ``folder``."""
    import numpy as np

    trimesh = _trimesh()
    scene = trimesh.load(str(source), force="scene")
    if not scene.geometry:  # trimesh read nothing (garbage, or an empty file): say so
        raise FreeswingError(f"the mesh {source.name} holds no geometry that trimesh can read")
    name = source.stem + target
    if target == ".gltf":
        # Drake turns a glTF's +y into its +z; these meshes are z-up: turn them back.
        scene = scene.copy()
        scene.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
        files = scene.export(file_type="gltf", embed_buffers=True)
        ((_, data),) = files.items()
        document = json.loads(data)
        for material in document.get("materials", []):
            pbr = material.setdefault("pbrMetallicRoughness", {})
            rgba = pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])
            pbr["baseColorFactor"] = [_srgb_to_linear(c) for c in rgba[:3]] + list(rgba[3:])
        (folder / name).write_text(json.dumps(document))
    else:
        from trimesh.exchange.obj import export_obj

        text, extra = export_obj(
            scene, include_texture=True, return_texture=True, mtl_name=source.stem + ".mtl"
        )
        (folder / name).write_text(text)
        for extra_name, data in extra.items():
            (folder / extra_name).write_bytes(data)


def _check_file(what: str, path) -> Path:
    """``path`` as a Path when it is a regular file, else one sentence: it does not exist,
    or it is a folder (or something else)."""
    path = Path(path)
    try:
        exists, is_file = path.exists(), path.is_file()
    except (OSError, RuntimeError, ValueError):  # a link loop, a NUL in the name
        exists, is_file = True, False
    if not exists:
        raise FreeswingError(f"the {what} {str(path)!r} does not exist")
    if not is_file:
        kind = "a folder" if path.is_dir() else "not a regular file"
        raise FreeswingError(f"the {what} {str(path)!r} is {kind}, not a file")
    return path


def convert(source: str | os.PathLike, target: Literal[".gltf", ".obj"]) -> tuple[Path, bool]:
    """The cached conversion of mesh file ``source`` to ``target`` (".gltf" or ".obj").

    Returns (the converted file, whether it came from the cache).
    """
    source = _check_file("mesh file", source)
    key = f"{_sha256(source)[:32]}-{target.lstrip('.')}-v{CONVERTER_VERSION}"
    root = cache_root()
    folder = root / key
    out = folder / (source.stem + target)
    if out.is_file():
        return out, True
    root.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=".tmp-", dir=root))
    try:
        try:
            _export(source, target, scratch)
        except FreeswingError:
            raise
        except Exception as error:  # trimesh's and pycollada's many failure types
            raise FreeswingError(
                f"the mesh {source.name} could not be converted to {target}: "
                f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"
            ) from None
        try:
            os.rename(scratch, folder)  # atomic publish
        except OSError:  # another process published it first: use theirs
            if not out.is_file():
                raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return out, False


def resolve_mesh(uri: str, urdf_folder: Path, package_map: PackageMap) -> Path:
    """A ``<mesh filename>`` as a file path (``package_map``: Drake's PackageMap)."""
    if uri.startswith("package://"):
        package, _, relative = uri[len("package://") :].partition("/")
        if not package_map.Contains(package):
            raise FreeswingError(
                f"the mesh {uri!r} is in package {package!r}, which the model's package_map "
                "does not name"
            )
        return Path(package_map.GetPath(package)) / relative
    if uri.startswith("file://"):
        return Path(unquote(urlparse(uri).path))
    path = Path(uri)
    return path if path.is_absolute() else urdf_folder / path


def drake_ready_urdf(urdf_file: str | os.PathLike, package_map: PackageMap) -> tuple[str, dict]:
    """The URDF's text with every mesh in a format Drake reads, and counts of what was done.

    Args:
        urdf_file: the URDF's path.
        package_map: Drake's PackageMap the model's ``package://`` URLs resolve in.

    Returns:
        (text, {"converted": n, "cached": n, "kept": n}).

    Raises:
        FreeswingError: a mesh file is missing, or cannot be converted.
    """
    urdf_file = _check_file("URDF file", urdf_file)
    try:
        tree = ElementTree.parse(urdf_file)
    except (OSError, ElementTree.ParseError) as error:
        raise FreeswingError(
            f"the URDF file {str(urdf_file)!r} is not readable XML: {error}"
        ) from None
    counts = {"converted": 0, "cached": 0, "kept": 0}
    for role, target in TARGET_FORMAT.items():
        for element in tree.getroot().iter(role):
            mesh = element.find("geometry/mesh")
            if mesh is None or not mesh.get("filename"):
                continue
            source = resolve_mesh(mesh.get("filename"), urdf_file.parent, package_map)
            if not source.is_file():
                raise FreeswingError(
                    f"the mesh {mesh.get('filename')!r} of {urdf_file.name} is not a file"
                )
            if source.suffix.lower() in DRAKE_READS:
                mesh.set("filename", source.resolve().as_uri())
                counts["kept"] += 1
                continue
            out, cached = convert(source, target)
            mesh.set("filename", out.as_uri())
            counts["cached" if cached else "converted"] += 1
    return ElementTree.tostring(tree.getroot(), encoding="unicode"), counts


def needs_conversion(urdf_file: str | os.PathLike) -> bool:
    """Whether a URDF names any mesh in a format a Drake SceneGraph does not read (False
    for a file that is not a URDF); a file that is missing, or a folder, is refused."""
    urdf_file = _check_file("URDF file", urdf_file)
    try:
        root = ElementTree.parse(urdf_file).getroot()
    except (OSError, ElementTree.ParseError):
        return False
    if root.tag != "robot":
        return False
    for mesh in root.iter("mesh"):
        name = mesh.get("filename") or ""
        if name and Path(urlparse(name).path or name).suffix.lower() not in DRAKE_READS:
            return True
    return False


check_arguments(globals())
