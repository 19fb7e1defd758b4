"""A thin plate with an image on its front face, as the mesh files a
renderer reads (.obj, .mtl, .png): a printed marker or a calibration board
in a rendered scene."""

import numpy as np


def write_textured_plate(obj, image, front, back_offset, material, white_uv):
    """Writes `obj`, its .mtl and its .png beside it.

    Args:
        obj: Path of the .obj (the .mtl and .png take its stem).
        image: The front face's texture (an OpenCV image).
        front: (4, 3) the front face's corners, counter-clockwise seen from
            outside the plate, at the image's texture corners (0, 0),
            (1, 0), (1, 1), (0, 1) (OpenCV's image bottom-left first).
        back_offset: (3,) from the front face to the back face (the
            plate's thickness, into the plate).
        material: The material's name.
        white_uv: Texture coordinate (u, u) of a white pixel of the image,
            which every face but the front samples.

    Returns:
        `obj`.
    """
    import cv2

    png, mtl = obj.with_suffix(".png"), obj.with_suffix(".mtl")
    cv2.imwrite(str(png), image)
    mtl.write_text(
        f"newmtl {material}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\n"
        f"map_Kd {png.name}\n"
    )
    front = np.asarray(front, dtype=float)
    offset = np.asarray(back_offset, dtype=float)
    vertices = np.vstack([front, front + offset])  # OBJ index i + 1
    # (vertex indices, outward normal) per face: front, back, 4 sides.
    out = offset / np.linalg.norm(offset)
    faces = [((1, 2, 3, 4), -out), ((8, 7, 6, 5), out)]
    for a in range(1, 5):
        b = a % 4 + 1
        side = np.cross(offset, vertices[b - 1] - vertices[a - 1])
        faces.append(((a, a + 4, b + 4, b), side / np.linalg.norm(side)))
    lines = [f"mtllib {mtl.name}", f"usemtl {material}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    lines.append(f"vt {white_uv} {white_uv}")
    lines += [f"vn {x:g} {y:g} {z:g}" for _, (x, y, z) in faces]
    for n, (corners, _) in enumerate(faces, 1):
        uv = (1, 2, 3, 4) if n == 1 else (5,) * 4
        lines.append(
            "f "
            + " ".join(f"{i}/{t}/{n}" for i, t in zip(corners, uv, strict=True))
        )
    tmp = obj.with_suffix(".obj.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(obj)
    return obj
