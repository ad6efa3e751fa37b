"""A corpus of Mitsuba XML scenes written by the tests: what Mitsuba's XML can say and what real scenes do.

Every scene is written here (no downloads) under one folder, laid out as Mitsuba's own test scenes are:
shared meshes and textures under ``common/``, the scenes under ``scenes/<name>/``, which reach ``common/``
through ``<path value="../../common"/>``. Between them they use ``<path>``, nested ``<include>``,
``<default>`` / ``$param``, ``<ref>``, ``shapegroup`` / ``instance``, OBJ, PLY and ``.serialized`` meshes,
bitmap textures, environment maps, several sensors, a sensor without a film, sensors with near/far clips
that cut the scene, luminance / rgba / xyz films, a ``radiancemeter`` and lincam's own sensors. Films are
tiny (at most 40 x 30, but for the filmless sensor's Mitsuba default of 768 x 576).

:func:`write_corpus` returns ``{name: path}``; :data:`SENSORS` lists, per scene, its sensors' types.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from user_scenes import write_obj_box

__all__ = ["write_corpus", "write_far", "write_serialized", "SENSORS", "MATCHED_KIND", "FAR"]

#: The sensor types of each corpus scene, in Mitsuba's order (``mi.load_file(...).sensors()``).
SENSORS = {
    "studio": ("perspective", "orthographic"),
    "envlit": ("perspective",),
    "films": ("perspective", "perspective", "perspective"),
    "meter": ("radiancemeter", "two_slit", "linear_pinhole"),
    "far": ("perspective",),
    "graze": ("perspective",),
}

#: The camera kind that has the rays of a scene sensor type (its image equals the scene's render).
MATCHED_KIND = {"perspective": "pinhole", "orthographic": "orthographic", "two_slit": "two-slit",
                "linear_pinhole": "pinhole"}

#: How far the ``far`` scene (and its sensor) is moved from the origin, in scene units.
FAR = 1.0e5


def _ply_ball(path: Path, centre: tuple, radius: float, n: int = 10) -> None:
    """A UV sphere as a binary little-endian PLY (Mitsuba's exporters write binary PLY)."""
    c = np.asarray(centre, float)
    verts = [c + radius * np.array([0, 1.0, 0])]
    m = 2 * n
    for i in range(1, n):
        th = np.pi * i / n
        for j in range(m):
            ph = np.pi * j / n
            verts.append(c + radius * np.array([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)]))
    verts.append(c + radius * np.array([0, -1.0, 0]))
    faces = [(0, 1 + (j + 1) % m, 1 + j) for j in range(m)]
    for i in range(n - 2):
        for j in range(m):
            a, b = 1 + i * m + j, 1 + i * m + (j + 1) % m
            faces += [(a, b, b + m), (a, b + m, a + m)]
    last, base = len(verts) - 1, 1 + (n - 2) * m
    faces += [(last, base + j, base + (j + 1) % m) for j in range(m)]
    head = "\n".join(["ply", "format binary_little_endian 1.0", f"element vertex {len(verts)}",
                      "property float x", "property float y", "property float z", f"element face {len(faces)}",
                      "property list uchar int vertex_indices", "end_header"]) + "\n"
    body = np.asarray(verts, dtype="<f4").tobytes()
    body += b"".join(struct.pack("<Biii", 3, *f) for f in faces)
    path.write_bytes(head.encode("ascii") + body)


def write_serialized(path: Path, vertices: np.ndarray, faces: np.ndarray, name: str = "mesh") -> Path:
    """One triangle mesh in Mitsuba's ``.serialized`` format (version 4, single precision, no normals).

    The format, as Mitsuba's ``serialized`` plugin documents it: a ``uint16`` magic ``0x041C`` and a
    ``uint16`` version, then a zlib stream of ``uint32`` flags (``0x1000``: single precision), the mesh name
    (UTF-8, NUL-terminated), ``uint64`` vertex and triangle counts, the float32 positions and the ``uint32``
    indices; the file ends with the ``uint64`` offset of each mesh and the ``uint32`` number of meshes.
    """
    v = np.ascontiguousarray(vertices, dtype="<f4")
    f = np.ascontiguousarray(faces, dtype="<u4")
    payload = struct.pack("<I", 0x1000) + name.encode("utf-8") + b"\0"
    payload += struct.pack("<QQ", len(v), len(f)) + v.tobytes() + f.tobytes()
    data = struct.pack("<HH", 0x041C, 4) + zlib.compress(payload) + struct.pack("<QI", 0, 1)
    path.write_bytes(data)
    return path


def _wedge() -> tuple[np.ndarray, np.ndarray]:
    """A triangular prism (a wedge): 6 vertices, 8 triangles."""
    v = np.array([[-1, 0, -1], [1, 0, -1], [0, 1.2, -1], [-1, 0, 1], [1, 0, 1], [0, 1.2, 1]], dtype=float)
    f = np.array([[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]])
    return v, f


def _textures(folder: Path) -> None:
    import mitsuba as mi

    i, j = np.meshgrid(np.arange(32), np.arange(32), indexing="ij")
    chk = np.where(((i // 4) + (j // 4)) % 2 == 0, 0.8, 0.15).astype(np.float32)
    img = np.stack([chk, 0.9 * chk, 0.6 + 0.2 * chk], axis=2)
    mi.Bitmap((np.clip(img, 0, 1) * 255).astype(np.uint8)).write(str(folder / "checker.png"))
    h, w = 16, 32
    v = np.linspace(0, 1, h)[:, None, None] * np.ones((1, w, 1))
    u = np.linspace(0, 1, w)[None, :, None] * np.ones((h, 1, 1))
    sky = np.concatenate([0.3 + 0.7 * u, 0.4 + 0.6 * (1 - v), 0.5 + 0.5 * v], axis=2).astype(np.float32)
    mi.Bitmap(sky).write(str(folder / "sky.exr"))


def _common(root: Path) -> None:
    meshes, tex = root / "common" / "meshes", root / "common" / "textures"
    meshes.mkdir(parents=True, exist_ok=True)
    tex.mkdir(parents=True, exist_ok=True)
    write_obj_box(meshes / "block.obj", (-1.6, 0, -0.4), (-0.4, 1.5, 0.8), rot_deg=25)
    _ply_ball(meshes / "ball.ply", (0.9, 0.6, -0.2), 0.6)
    write_serialized(meshes / "wedge.serialized", *_wedge())
    _textures(tex)


_MATERIALS = """<scene version="3.0.0">
    <bsdf type="diffuse" id="floor_mat">
        <texture type="bitmap" name="reflectance"><string name="filename" value="textures/checker.png"/></texture>
    </bsdf>
    <bsdf type="diffuse" id="clay"><rgb name="reflectance" value="$clay"/></bsdf>
    <bsdf type="roughconductor" id="metal"><string name="material" value="Cu"/>
        <float name="alpha" value="0.25"/></bsdf>
    <bsdf type="plastic" id="plastic"><rgb name="diffuse_reflectance" value="0.1, 0.3, 0.6"/></bsdf>
</scene>
"""


def _studio(root: Path) -> Path:
    """The main scene: ``<path>``, nested includes (scene -> parts/view.xml -> parts/sensors.xml), ``$param``
    defaults (spp, film width, a colour), ``<ref>`` materials, OBJ / PLY / serialized meshes, a bitmap texture,
    a shapegroup instanced twice, an area light and an environment map. Sensor 0: perspective with near/far
    clips that cut the scene (``$near`` 5.5 and ``$far`` 11: the ground's front edge and its far end; the eye is
    7.9 units from the centre); sensor 1: orthographic with no
    film (Mitsuba's default 768 x 576 hdrfilm)."""
    d = root / "scenes" / "studio"
    (d / "parts").mkdir(parents=True, exist_ok=True)
    (d / "parts" / "sensors.xml").write_text("""<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="42"/>
        <float name="near_clip" value="$near"/>
        <float name="far_clip" value="$far"/>
        <transform name="to_world"><lookat origin="1.5, 3.2, -7" target="0, 0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="24"/>
            <rfilter type="box"/></film>
    </sensor>
    <sensor type="orthographic">
        <transform name="to_world"><scale x="3.5" y="3.5"/>
            <lookat origin="-6, 5, -6" target="0, 0.5, 0" up="0, 1, 0"/></transform>
    </sensor>
</scene>
""")
    (d / "parts" / "view.xml").write_text("""<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <include filename="parts/sensors.xml"/>
</scene>
""")
    (d / "parts" / "materials.xml").write_text(_MATERIALS)
    (d / "scene.xml").write_text("""<scene version="3.0.0">
    <path value="../../common"/>
    <default name="spp" value="4"/>
    <default name="w" value="32"/>
    <default name="clay" value="0.7, 0.45, 0.3"/>
    <default name="near" value="5.5"/>
    <default name="far" value="11"/>
    <include filename="parts/view.xml"/>
    <include filename="parts/materials.xml"/>
    <shape type="rectangle">
        <transform name="to_world"><scale x="6" y="6"/><rotate x="1" angle="-90"/></transform>
        <ref id="floor_mat"/>
    </shape>
    <shape type="obj"><string name="filename" value="meshes/block.obj"/><ref id="clay"/></shape>
    <shape type="ply"><string name="filename" value="meshes/ball.ply"/><ref id="metal"/></shape>
    <shape type="serialized"><string name="filename" value="meshes/wedge.serialized"/>
        <transform name="to_world"><scale value="0.6"/><translate x="0.2" y="0" z="2"/></transform>
        <ref id="plastic"/></shape>
    <shape type="shapegroup" id="pair">
        <shape type="sphere"><point name="center" x="0" y="0.3" z="0"/><float name="radius" value="0.3"/>
            <ref id="clay"/></shape>
        <shape type="cube"><transform name="to_world"><scale value="0.2"/><translate x="0.6" y="0.2"/></transform>
            <ref id="plastic"/></shape>
    </shape>
    <shape type="instance"><ref id="pair"/>
        <transform name="to_world"><translate x="-2.2" z="-2"/></transform></shape>
    <shape type="instance"><ref id="pair"/>
        <transform name="to_world"><rotate y="1" angle="40"/><translate x="2.4" z="1.5"/></transform></shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="1.2" y="1.2"/><rotate x="1" angle="90"/><translate y="4"/></transform>
        <emitter type="area"><rgb name="radiance" value="6, 5.5, 5"/></emitter>
    </shape>
    <emitter type="envmap"><string name="filename" value="textures/sky.exr"/><float name="scale" value="0.6"/>
    </emitter>
</scene>
""")
    return d / "scene.xml"


def _envlit(root: Path) -> Path:
    """Spheres under an environment map, rendered by the light tracer (``ptracer``, max depth 2), as Mitsuba's
    ``bsdf_spheres/test_envmap_path.xml`` (there with the path tracer)."""
    d = root / "scenes" / "envlit"
    d.mkdir(parents=True, exist_ok=True)
    (d / "scene.xml").write_text("""<scene version="3.0.0">
    <path value="../../common"/>
    <integrator type="ptracer"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="2.5, 1.5, -6" target="0, 0.3, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/>
            <rfilter type="box"/></film>
    </sensor>
    <shape type="sphere"><point name="center" x="-0.8" y="0.3" z="0"/><float name="radius" value="0.7"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.5, 0.3"/></bsdf></shape>
    <shape type="sphere"><point name="center" x="0.9" y="0.1" z="0.4"/><float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.6, 0.8"/></bsdf></shape>
    <emitter type="envmap"><string name="filename" value="textures/sky.exr"/></emitter>
</scene>
""")
    return d / "scene.xml"


def _films(root: Path) -> Path:
    """Three perspective sensors with luminance, rgba and xyz films (Mitsuba's channel names: Y; R, G, B, A;
    X, Y, Z), a constant environment and an OBJ block."""
    d = root / "scenes" / "films"
    d.mkdir(parents=True, exist_ok=True)
    sensors = []
    for k, (fmt, eye) in enumerate([("luminance", "0, 2, -6"), ("rgba", "4, 2.5, -4"), ("xyz", "-4, 3, -5")]):
        sensors.append(f"""    <sensor type="perspective"><float name="fov" value="{35 + 5 * k}"/>
        <transform name="to_world"><lookat origin="{eye}" target="0, 0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="{20 + 4 * k}"/><integer name="height" value="16"/>
            <string name="pixel_format" value="{fmt}"/><rfilter type="box"/></film>
    </sensor>""")
    (d / "scene.xml").write_text("""<scene version="3.0.0">
    <path value="../../common"/>
""" + "\n".join(sensors) + """
    <shape type="obj"><string name="filename" value="meshes/block.obj"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.3, 0.2"/></bsdf></shape>
    <shape type="rectangle"><transform name="to_world"><scale x="4" y="4"/><rotate x="1" angle="-90"/></transform>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.8"/></emitter>
</scene>
""")
    return d / "scene.xml"


def _meter(root: Path) -> Path:
    """A radiancemeter (``<point>``/``<vector>`` properties) as sensor 0, then lincam's own ``two_slit`` (its slits
    given as ``<point>``/``<vector>``) and ``linear_pinhole`` sensors; a ball and a block under a constant sky."""
    d = root / "scenes" / "meter"
    d.mkdir(parents=True, exist_ok=True)
    (d / "scene.xml").write_text("""<scene version="3.0.0">
    <path value="../../common"/>
    <sensor type="radiancemeter">
        <point name="origin" x="0" y="1" z="-6"/><vector name="direction" x="0" y="-0.1" z="1"/>
        <film type="hdrfilm"><integer name="width" value="1"/><integer name="height" value="1"/>
            <string name="pixel_format" value="rgb"/><rfilter type="box"/></film>
    </sensor>
    <sensor type="two_slit">
        <point name="slit1_point" x="0" y="0" z="-1"/><vector name="slit1_dir" x="0" y="1" z="0"/>
        <point name="slit2_point" x="0" y="0" z="-2.5"/><vector name="slit2_dir" x="1" y="0" z="0"/>
        <float name="retina_width" value="1.2"/>
        <transform name="to_world"><lookat origin="0.5, 1.5, -5" target="0, 0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="18"/>
            <rfilter type="box"/></film>
    </sensor>
    <sensor type="linear_pinhole"><float name="fov" value="38"/>
        <transform name="to_world"><lookat origin="-3, 2, -5" target="0, 0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="18"/>
            <rfilter type="box"/></film>
    </sensor>
    <shape type="ply"><string name="filename" value="meshes/ball.ply"/></shape>
    <shape type="obj"><string name="filename" value="meshes/block.obj"/></shape>
    <shape type="rectangle"><transform name="to_world"><scale x="4" y="4"/><rotate x="1" angle="-90"/></transform>
    </shape>
    <emitter type="constant"/>
</scene>
""")
    return d / "scene.xml"


def write_far(root: Path, far: float = FAR) -> Path:
    """A 2-unit scene and its sensor (40 x 30, about 11 px per unit) moved ``far`` units from the origin."""
    d = root / "scenes" / ("far" if far == FAR else f"far_{far:g}")
    d.mkdir(parents=True, exist_ok=True)
    o = np.array([0.6, 0.48, -0.64]) * far
    t = f'<translate x="{o[0]}" y="{o[1]}" z="{o[2]}"/>'
    (d / "scene.xml").write_text(f"""<scene version="3.0.0">
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="{o[0] + 1}, {o[1] + 1.5}, {o[2] - 5}"
            target="{o[0]}, {o[1] + 0.5}, {o[2]}" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="30"/>
            <rfilter type="box"/></film>
    </sensor>
    <shape type="cube"><transform name="to_world"><scale value="0.5"/><rotate y="1" angle="30"/>
        <translate y="0.5"/>{t}</transform></shape>
    <shape type="sphere"><transform name="to_world"><scale value="0.4"/><translate x="1.2" y="0.4"/>{t}</transform>
    </shape>
    <shape type="rectangle"><transform name="to_world"><scale x="3" y="3"/><rotate x="1" angle="-90"/>{t}
        </transform></shape>
    <emitter type="constant"/>
</scene>
""")
    return d / "scene.xml"


def _graze(root: Path) -> Path:
    """A 80-unit ground rectangle seen almost edge-on (eye 0.6 units above it), a sphere and a cube on it, at
    160 x 120: Mitsuba's interpolated hit points ``si.p`` of such grazing rays lie visibly off the rays (as on
    Mitsuba's material-preview scene)."""
    d = root / "scenes" / "graze"
    d.mkdir(parents=True, exist_ok=True)
    (d / "scene.xml").write_text("""<scene version="3.0.0">
    <sensor type="perspective"><float name="fov" value="35"/>
        <transform name="to_world"><lookat origin="0, 0.6, -8" target="0, 0.2, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
        <film type="hdrfilm"><integer name="width" value="160"/><integer name="height" value="120"/>
            <rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle"><transform name="to_world"><scale x="40" y="40"/><rotate x="1" angle="-90"/></transform>
    </shape>
    <shape type="sphere"><point name="center" x="0" y="1" z="0"/><float name="radius" value="1"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.5"/><rotate y="1" angle="30"/>
        <translate x="2" y="0.5" z="1"/></transform></shape>
    <emitter type="constant"/>
</scene>
""")
    return d / "scene.xml"


def write_corpus(root: Path) -> dict[str, Path]:
    """Write every corpus scene (and the shared meshes and textures) under ``root``; ``{name: scene.xml}``."""
    root = Path(root)
    _common(root)
    return {"studio": _studio(root), "envlit": _envlit(root), "films": _films(root), "meter": _meter(root),
            "far": write_far(root), "graze": _graze(root)}
