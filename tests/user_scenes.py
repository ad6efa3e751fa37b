"""Mitsuba XML scenes shaped like users' scenes, written by the tests: OBJ/PLY meshes, includes, defaults, refs.

The room is a Cornell-box-like space 550 units wide (x, y in [0, 550], z in [0, 560]) seen from
(278, 273, -800), as in the Mitsuba data repository's ``cbox``: coordinates in the hundreds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_obj_box", "write_ply_sphere", "write_room", "write_mixed_emitters", "EYE", "TARGET", "FOV"]

EYE = (278.0, 273.0, -800.0)
TARGET = (278.0, 273.0, -799.0)
FOV = 39.3077


def write_obj_box(path: Path, lo: tuple, hi: tuple, rot_deg: float = 0.0) -> Path:
    """An axis-aligned box (rotated about y by ``rot_deg`` around its centre) as a Wavefront OBJ, 12 triangles."""
    lo_, hi_ = np.asarray(lo, float), np.asarray(hi, float)
    c = 0.5 * (lo_ + hi_)
    v = np.array([[x, y, z] for x in (lo_[0], hi_[0]) for y in (lo_[1], hi_[1]) for z in (lo_[2], hi_[2])])
    a = np.radians(rot_deg)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    v = (v - c) @ R.T + c
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    lines = ["# box written by the lincam tests", "o box"] + [f"v {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" for p in v]
    for q in quads:
        lines.append(f"f {q[0] + 1} {q[1] + 1} {q[2] + 1}")
        lines.append(f"f {q[0] + 1} {q[2] + 1} {q[3] + 1}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def write_ply_sphere(path: Path, centre: tuple, radius: float, n: int = 16) -> Path:
    """A UV sphere as an ASCII PLY (vertices and triangles)."""
    c = np.asarray(centre, float)
    verts = [c + radius * np.array([0, 1.0, 0])]
    for i in range(1, n):
        th = np.pi * i / n
        for j in range(2 * n):
            ph = np.pi * j / n
            verts.append(c + radius * np.array([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)]))
    verts.append(c + radius * np.array([0, -1.0, 0]))
    m = 2 * n
    faces = []
    for j in range(m):
        faces.append((0, 1 + (j + 1) % m, 1 + j))
    for i in range(n - 2):
        for j in range(m):
            a, b = 1 + i * m + j, 1 + i * m + (j + 1) % m
            faces += [(a, b, b + m), (a, b + m, a + m)]
    last = len(verts) - 1
    base = 1 + (n - 2) * m
    for j in range(m):
        faces.append((last, base + j, base + (j + 1) % m))
    head = ["ply", "format ascii 1.0", f"element vertex {len(verts)}", "property float x", "property float y",
            "property float z", f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    body = [f"{p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" for p in verts] + [f"3 {a} {b} {c_}" for a, b, c_ in faces]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(head + body) + "\n")
    return path


def _sensor_xml(kind: str = "perspective", eye: tuple = EYE, target: tuple = (278.0, 273.0, 0.0), fov: float = FOV,
                sampler: str = "stratified", film_extra: str = "") -> str:
    lens = f'<float name="fov" value="{fov}"/>' if kind == "perspective" else ""
    scale = '<scale x="300" y="300"/>' if kind == "orthographic" else ""
    return f"""
    <sensor type="{kind}">
        {lens}
        <transform name="to_world">
            {scale}
            <lookat origin="{eye[0]}, {eye[1]}, {eye[2]}" target="{target[0]}, {target[1]}, {target[2]}"
                    up="0, 1, 0"/>
        </transform>
        <sampler type="{sampler}">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <string name="pixel_format" value="rgb"/>
            {film_extra}
            <rfilter type="box"/>
        </film>
    </sensor>"""


def write_room(folder: Path, *, sensor: str = "perspective", extra_sensors: str = "", integrator: str = "path",
               spp: int = 16, res: int = 64, sensor_in_include: bool = True) -> Path:
    """The room scene: ``scene.xml`` with ``<default>`` spp/res, an include for the camera and integrator
    (``parts/camera.xml``), one for materials (``parts/materials.xml``, referenced by id), OBJ boxes and a
    PLY sphere under ``meshes/``, and a rectangular area light under the ceiling."""
    folder = Path(folder)
    meshes = folder / "meshes"
    write_obj_box(meshes / "tall.obj", (265, 0, 296), (430, 330, 460), rot_deg=17)
    write_obj_box(meshes / "short.obj", (130, 0, 65), (290, 165, 225), rot_deg=-17)
    write_ply_sphere(meshes / "ball.ply", (400, 80, 120), 80)
    walls = {"floor": (0, 0, 0, 550, 0, 560), "ceiling": (0, 549, 0, 550, 549, 560), "back": (0, 0, 559, 550, 549, 559),
             "left": (549, 0, 0, 549, 549, 560), "right": (0, 0, 0, 0, 549, 560)}
    for name, (x0, y0, z0, x1, y1, z1) in walls.items():
        lo = (x0 - (1 if x0 == x1 else 0), y0 - (1 if y0 == y1 else 0), z0 - (1 if z0 == z1 else 0))
        write_obj_box(meshes / f"{name}.obj", lo, (x1, y1, z1))
    parts = folder / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    cam = f"""<scene version="3.0.0">
    <integrator type="{integrator}">
        <integer name="max_depth" value="4"/>
    </integrator>
    {_sensor_xml(sensor)}
    {extra_sensors}
</scene>
"""
    (parts / "camera.xml").write_text(cam)
    (parts / "materials.xml").write_text("""<scene version="3.0.0">
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.72, 0.7, 0.66"/></bsdf>
    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.6, 0.05, 0.05"/></bsdf>
    <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0.12, 0.45, 0.1"/></bsdf>
    <bsdf type="roughconductor" id="metal"><string name="material" value="Al"/>
        <float name="alpha" value="0.2"/></bsdf>
</scene>
""")
    colour = {"left": "red", "right": "green"}
    shapes = "\n".join(f"""    <shape type="obj" id="{n}"><string name="filename" value="meshes/{n}.obj"/>
        <ref id="{colour.get(n, 'white')}"/></shape>""" for n in walls)
    inc = '<include filename="parts/camera.xml"/>' if sensor_in_include else cam.split(">", 1)[1].rsplit("<", 1)[0]
    (folder / "scene.xml").write_text(f"""<scene version="3.0.0">
    <default name="spp" value="{spp}"/>
    <default name="res" value="{res}"/>
    {inc}
    <include filename="parts/materials.xml"/>
{shapes}
    <shape type="obj"><string name="filename" value="meshes/tall.obj"/><ref id="white"/></shape>
    <shape type="obj"><string name="filename" value="meshes/short.obj"/><ref id="white"/></shape>
    <shape type="ply"><string name="filename" value="meshes/ball.ply"/><ref id="metal"/></shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="65" y="52"/><rotate x="1" angle="90"/><translate x="278" y="546" z="280"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="18, 15, 10"/></emitter>
    </shape>
</scene>
""")
    return folder / "scene.xml"


def write_mixed_emitters(folder: Path, *, res: int = 48, spp: int = 64) -> Path:
    """A floor, two meshes and four kinds of light (spot, point, area, an environment map written here), lit
    for the light tracer: ``integrator`` is ``ptracer``."""
    folder = Path(folder)
    write_obj_box(folder / "meshes" / "block.obj", (150, 0, 150), (300, 200, 300), rot_deg=25)
    write_ply_sphere(folder / "meshes" / "ball.ply", (400, 90, 250), 90)
    write_obj_box(folder / "meshes" / "floor.obj", (-400, -2, -200), (1000, 0, 900))
    import mitsuba as mi

    env = np.zeros((16, 32, 3), dtype=np.float32)
    env[:8] = [0.4, 0.5, 0.8]
    env[8:] = [0.15, 0.12, 0.1]
    mi.Bitmap(env).write(str(folder / "sky.exr"))
    (folder / "scene.xml").write_text(f"""<scene version="3.0.0">
    <default name="spp" value="{spp}"/>
    <default name="res" value="{res}"/>
    <integrator type="ptracer"><integer name="max_depth" value="4"/></integrator>
    {_sensor_xml("perspective", eye=(278, 300, -700), target=(278, 100, 250), sampler="independent")}
    <bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.6"/></bsdf>
    <shape type="obj"><string name="filename" value="meshes/floor.obj"/><ref id="grey"/></shape>
    <shape type="obj"><string name="filename" value="meshes/block.obj"/><ref id="grey"/></shape>
    <shape type="ply"><string name="filename" value="meshes/ball.ply"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.4, 0.2"/></bsdf></shape>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="100, 500, 0" target="250, 0, 250"/></transform>
        <rgb name="intensity" value="400000"/>
        <float name="cutoff_angle" value="30"/>
    </emitter>
    <emitter type="point">
        <point name="position" x="500" y="350" z="50"/>
        <rgb name="intensity" value="150000"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale x="60" y="60"/><rotate x="1" angle="90"/>
            <translate x="300" y="450" z="400"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="envmap"><string name="filename" value="sky.exr"/></emitter>
</scene>
""")
    return folder / "scene.xml"
