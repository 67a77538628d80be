"""The type stubs name everything the extension module exposes."""
import ast
from pathlib import Path

import freeform as ff
from freeform import _core


def stub_names():
    tree = ast.parse((Path(ff.__file__).parent / "_core.pyi").read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        elif isinstance(node, (ast.AnnAssign, ast.Assign)):
            top.update(t.id for t in ([node.target] if isinstance(node, ast.AnnAssign) else node.targets)
                       if isinstance(t, ast.Name))
        if isinstance(node, ast.ClassDef):
            members[node.name] = {n.name if isinstance(n, ast.FunctionDef) else n.target.id
                                  for n in node.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign))}
    return top, members


def test_every_public_name_has_a_stub():
    top, members = stub_names()
    public = {n for n in dir(_core) if not n.startswith("_")}
    assert public - top == set()
    for name, cls in vars(_core).items():
        if isinstance(cls, type) and not issubclass(cls, Exception):
            exposed = {n for n in vars(cls) if not n.startswith("_")}
            assert exposed - members[name] == set(), name
    # and the package's own module has the stubs beside it
    assert (Path(ff.__file__).parent / "py.typed").exists()
