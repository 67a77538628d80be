"""The bundled scene scripts' one way to write a mesh: an OBJ of vertices and 1-based triangles."""


def write_obj(path, vertices, faces, writer):
    """Writes `vertices` (x, y, z) and `faces` (1-based index triples) to `path`, naming `writer`."""
    with open(path, "w") as out:
        out.write("# written by %s\n" % writer)
        for p in vertices:
            out.write("v %.6g %.6g %.6g\n" % tuple(p))
        for t in faces:
            out.write("f %d %d %d\n" % tuple(t))
