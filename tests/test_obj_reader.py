"""core/obj.py on small OBJ/MTL texts written here: the quirks of the Sweet Home 3D files."""

import numpy as np
import pytest

from furniture_colorizer.core import obj

SQUARE_AND_PENTAGON = """\
# a quad and a pentagon in two groups with two materials
mtllib test.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vn 0 0 1
g Pied_1
usemtl wood
f 1/1/1 2/2/1 3/2/1 4/1/1
o Cushion
usemtl fabric
v 0 0 1
v 1 0 1
v 2 1 1
v 1 2 1
v 0 1 1
f -5 -4 -3 -2 -1
"""


def test_fan_triangulation_of_any_polygon():
    mesh = obj.parse_obj(SQUARE_AND_PENTAGON)
    assert mesh.vertices.shape == (9, 3)
    # quad -> 2 triangles, pentagon -> 3, all fans around the polygon's first corner
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [4, 7, 8]]
    assert mesh.n_texcoords == 2


def test_negative_indices_are_relative_to_the_vertices_read_so_far():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nf -4 -1 -2\n"
    mesh = obj.parse_obj(text)
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 3, 2]]


def test_groups_and_materials_per_triangle():
    mesh = obj.parse_obj(SQUARE_AND_PENTAGON)
    assert mesh.groups == ["Pied_1", "Cushion"]
    assert mesh.material_names == ["wood", "fabric"]
    assert mesh.tri_group.tolist() == [0, 0, 1, 1, 1]
    assert mesh.tri_material.tolist() == [0, 0, 1, 1, 1]
    # no MTL given: the materials are there, marked as not found, with the default colour
    assert not mesh.materials[0].found and mesh.materials[0].kd == obj.DEFAULT_KD
    assert mesh.mtllibs == ["test.mtl"]


def test_faces_without_group_or_material_use_the_defaults():
    mesh = obj.parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert mesh.groups == [obj.DEFAULT_GROUP] and mesh.material_names == [obj.DEFAULT_MATERIAL]


def test_slash_forms_continuations_and_extra_vertex_values():
    text = "v 0 0 0 1.0\nv 1 0 0 1.0\nv 0 1 0\\\n\nv 1 1 0\nf 1//1 2//1 \\\n 3//1\nf 2/1 4/1 3/1\n"
    # 'v 0 1 0\' continues onto an empty line; the face continues onto the next line
    mesh = obj.parse_obj(text)
    assert mesh.vertices.shape == (4, 3)
    assert mesh.triangles.tolist() == [[0, 1, 2], [1, 3, 2]]


def test_bad_faces_are_dropped_not_fatal():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\nf 0 1 2\nf 1 2\nf a b c\nf 1 2 3\nl 1 2\n"
    mesh = obj.parse_obj(text)
    assert mesh.triangles.tolist() == [[0, 1, 2]]
    assert len(mesh.tri_group) == len(mesh.tri_material) == 1


def test_empty_text_gives_empty_arrays():
    mesh = obj.parse_obj("# nothing\n")
    assert mesh.vertices.shape == (0, 3) and mesh.triangles.shape == (0, 3)


def test_mtl_colour_opacity_and_texture_with_options():
    mtl = obj.parse_mtl(
        "newmtl wood\nKd 0.5 0.25 0.1\nd 1.0\nmap_Kd -s 2 2 1 -bm 0.5 My Wood Texture.JPG\n"
        "newmtl glass\nKd 0.9 0.9 0.9\nTr 0.75\n"
        "newmtl smoked\nd 0.4\n"
    )
    assert mtl["wood"].kd == (0.5, 0.25, 0.1)
    assert mtl["wood"].texture == "My Wood Texture.JPG"
    assert mtl["glass"].opacity == pytest.approx(0.25)
    assert mtl["smoked"].opacity == pytest.approx(0.4) and mtl["smoked"].kd == obj.DEFAULT_KD


def test_read_obj_with_mtllib_latin1_names_and_fallback_materials(tmp_path):
    (tmp_path / "chair.mtl").write_bytes("newmtl cojín\nKd 1 0 0\nmap_Kd C:\\Users\\x\\Tela.JPG\n".encode("latin-1"))
    (tmp_path / "defaults.mtl").write_text("newmtl cojín\nKd 0 0 1\nnewmtl flgrey\nKd 0.5 0.5 0.5\n",
                                           encoding="latin-1")
    (tmp_path / "tela.jpg").write_bytes(b"not really a jpeg")
    text = "mtllib chair.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\ng asiento\nusemtl cojín\nf 1 2 3\nusemtl flgrey\nf 3 2 1\n"
    path = tmp_path / "chair.obj"
    path.write_bytes(text.encode("latin-1"))  # not valid UTF-8: read as latin-1
    mesh = obj.read_obj(path, extra_mtl=[tmp_path / "defaults.mtl"])
    assert mesh.material_names == ["cojín", "flgrey"]
    assert mesh.materials[0].kd == (1.0, 0.0, 0.0)  # the file's own MTL wins over the fallback
    assert mesh.materials[1].kd == (0.5, 0.5, 0.5) and mesh.materials[1].found
    assert mesh.groups == ["asiento"]
    # an absolute Windows path in map_Kd: the file with that base name beside the MTL, any case
    assert obj.resolve_texture(mesh.materials[0].texture, tmp_path) == tmp_path / "tela.jpg"
    assert obj.resolve_texture("missing.png", tmp_path) is None


def test_large_polygon_and_many_faces_stay_consistent():
    n = 40  # one 40-gon: 38 triangles, every one sharing corner 0
    text = "".join(f"v {np.cos(a)} {np.sin(a)} 0\n" for a in np.linspace(0, 6, n))
    text += "f " + " ".join(str(i + 1) for i in range(n)) + "\n"
    mesh = obj.parse_obj(text)
    assert mesh.triangles.shape == (n - 2, 3)
    assert (mesh.triangles[:, 0] == 0).all()
    assert (mesh.triangles[:, 2] - mesh.triangles[:, 1] == 1).all()
