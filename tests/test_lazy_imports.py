"""Rendering offscreen does not import what it never uses (trimesh's package, pyglet's viewer), and
everything still works when something does use them, or when pyrender imports in an unexpected way."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(code: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_render_leaves_trimesh_and_pyglet_unloaded_and_both_work_afterwards():
    out = run("""
        import json, sys
        import numpy as np
        from facerender import render as R
        img = R.render(np.zeros(66), size=32)
        kinds = {k: type(sys.modules[k]).__name__ if k in sys.modules else None
                 for k in ("trimesh", "pyglet", "scipy.spatial", "scipy.sparse", "pyrender.viewer")}
        import trimesh, pyrender
        box = trimesh.creation.box()                      # the real package loads on first use
        mesh = pyrender.Mesh.from_trimesh(box)            # pyrender's own trimesh path works
        again = R.render(np.zeros(66), size=32)
        print(json.dumps({"kinds": kinds, "faces": len(box.faces), "prims": len(mesh.primitives),
                          "same": bool(np.array_equal(img, again)), "real": type(sys.modules["trimesh"]).__name__,
                          "viewer": pyrender.Viewer.__module__}))
    """)
    assert out["kinds"]["trimesh"] == "_DeferredModule"
    assert out["kinds"]["pyglet"] is None and out["kinds"]["scipy.spatial"] is None
    assert out["kinds"]["scipy.sparse"] is None  # the first frames' normals are summed without it
    assert out["faces"] == 12 and out["prims"] == 1 and out["same"]
    assert out["real"] == "module"
    assert out["viewer"] == "facerender.backends"  # made on demand (needs a display, so not made here)


def test_an_unexpected_pyrender_falls_back_to_the_plain_import():
    # A pyrender whose import does not work with the stand-ins (simulated: its mesh module refuses while
    # trimesh is deferred) is imported the plain way, and renders the same pixels.
    out = run("""
        import json, sys, importlib.abc
        from facerender.backends import _DeferredModule
        class Refuse(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if name == "pyrender.mesh" and isinstance(sys.modules.get("trimesh"), _DeferredModule):
                    raise ImportError("this pyrender wants the real trimesh at import")
                return None
        sys.meta_path.insert(0, Refuse())
        import numpy as np
        from facerender import backends, render as R
        img = R.render(np.zeros(66), size=32)
        print(json.dumps({"trimesh": type(sys.modules["trimesh"]).__name__, "shape": list(img.shape),
                          "viewer": sys.modules["pyrender"].Viewer.__module__}))
    """)
    assert out == {"trimesh": "module", "shape": [32, 32, 3], "viewer": "pyrender.viewer"}


def test_render_leaves_networkx_and_freetype_unloaded_and_scenes_behave_as_with_networkx():
    # pyrender.scene keeps its transform tree in facerender's _SceneTree; the same scene built on the real
    # networkx gives the same poses, the same path order and the same errors.
    out = run("""
        import json, re, sys
        import numpy as np
        from facerender import render as R
        img = R.render(np.zeros(66), size=32)
        before = {k: type(sys.modules[k]).__name__ if k in sys.modules else None for k in ("networkx", "freetype")}
        import pyrender, pyrender.scene as ps
        shim = ps.nx
        rng = np.random.default_rng(3)

        def build():
            nodes = [pyrender.Node(matrix=np.vstack([rng.normal(size=(3, 4)), [0, 0, 0, 1]])) for _ in range(9)]
            scene = pyrender.Scene()
            parents = [None, 0, 0, 1, 3, 3, None, 6, 4]
            for i, p in enumerate(parents):
                scene.add_node(nodes[i], None if p is None else nodes[p])
            scene.remove_node(nodes[3])          # takes 4, 5 and 8 with it
            scene.remove_node(nodes[6])          # and 7 with it
            scene.add_node(nodes[6])
            scene.add_node(nodes[3], nodes[7])   # back (with 4, 5, 8, its children), under another parent
            poses = [scene.get_pose(n).tolist() for n in nodes if n in scene.nodes]
            paths = [[nodes.index(x) if x != "world" else -1 for x in scene._path_cache[n]]
                     for n in nodes if n in scene._path_cache]
            try:
                scene.remove_node(pyrender.Node())  # never added
                err = None
            except Exception as exc:
                err = [type(exc).__module__ + "." + type(exc).__name__, re.sub(" at 0x[0-9a-f]+", "", str(exc))]
            return poses, paths, err

        face = sys.modules["freetype"].Face(str(__import__("pathlib").Path(pyrender.__file__).parent
                                                / "fonts" / "OpenSans-Regular.ttf"))  # the real one loads now
        font = {"family": face.family_name.decode(), "module": type(sys.modules["freetype"]).__name__}
        state = rng.bit_generator.state
        ours = build()
        import networkx
        ps.nx = networkx
        rng.bit_generator.state = state
        theirs = build()
        ps.nx = shim
        print(json.dumps({"before": before, "font": font, "shim": type(shim).__name__, "same": ours == theirs,
                          "err": ours[2],
                          "paths": ours[1], "again": bool(np.array_equal(img, R.render(np.zeros(66), size=32)))}))
    """)
    assert out["before"] == {"networkx": None, "freetype": "_DeferredModule"}
    assert out["font"] == {"family": "Open Sans", "module": "module"}  # freetype works when a font is made
    assert out["shim"] == "_SceneGraphs" and out["same"] and out["again"]
    assert out["err"][0] == "networkx.exception.NetworkXError" and "is not in the digraph" in out["err"][1]
    assert [3, 7, 6, -1] in out["paths"]  # the re-parented node's path, up to the world


def test_pyrender_uses_only_the_scene_graph_calls_facerender_provides():
    # A newer pyrender that calls another networkx function or graph method would meet a name the tree lacks:
    # this fails first, naming it (add it to backends._SceneTree / SCENE_GRAPH_NAMES, or drop the tree).
    import re
    from importlib.util import find_spec

    from facerender.backends import SCENE_GRAPH_NAMES, _SceneGraphs, _SceneTree

    # pyrender's files, not an import: PyOpenGL imported bare here would fix this process's GL platform before
    # the renderer chooses one (a later test's renderer then refused)
    package = Path(find_spec("pyrender").origin).parent
    used_nx, used_graph = set(), set()
    for path in package.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        if path.name != "scene.py":
            assert "networkx" not in text and "_digraph" not in text, path
            continue
        used_nx |= set(re.findall(r"\bnx\.(\w+)", text))
        used_graph |= set(re.findall(r"_digraph\.(\w+)", text))
        assert re.findall(r"^\s*(?:import networkx as nx|from networkx|import networkx)\b.*$", text, re.M) == \
            ["import networkx as nx"]
    assert used_nx and used_nx <= set(SCENE_GRAPH_NAMES["nx"]), used_nx
    assert used_graph and used_graph <= set(SCENE_GRAPH_NAMES["graph"]), used_graph
    assert all(callable(getattr(_SceneGraphs, n, None)) for n in SCENE_GRAPH_NAMES["nx"])
    assert all(callable(getattr(_SceneTree, n, None)) for n in SCENE_GRAPH_NAMES["graph"])


def test_the_scene_tree_pickles_as_a_scene_graph_and_removes_in_linear_time():
    """A scene pickled here unpickles as the DiGraph of the loading process's pyrender.scene (networkx's own
    where pyrender was imported plainly); removing a node re-roots its children without scanning the tree."""
    import pickle

    from facerender.backends import _SceneTree, _scene_graph_from

    tree = _SceneTree()
    for k in range(5):
        tree.add_node(k)
    tree.add_edge(1, 0)
    tree.add_edge(2, 1)
    tree.add_edge(3, 1)
    again = pickle.loads(pickle.dumps(tree))
    assert type(again).__name__ in ("_SceneTree", "DiGraph")
    assert sorted(again.neighbors(2)) == [1] and sorted(again.neighbors(0)) == []
    tree.remove_node(1)
    assert list(tree.neighbors(2)) == [] and list(tree.neighbors(3)) == [] and 1 not in tree
    assert not tree._children.get(0)  # the removed node's own edge went too
    # in a process that imported pyrender plainly, the pickle is networkx's DiGraph with the same edges
    code = ("import pickle, sys, pyrender; g = pickle.loads(sys.stdin.buffer.read()); "
            "print(type(g).__module__.split('.')[0], sorted(g.neighbors(2)), sorted(g.neighbors(0)))")
    out = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(again), capture_output=True, check=True)
    assert out.stdout.decode().split() == ["networkx", "[1]", "[]"], out.stderr.decode()


def test_a_pyrender_whose_scene_calls_more_keeps_the_real_networkx(tmp_path):
    """The source check runs when facerender imports pyrender, not only in this suite: a scene.py that
    calls a graph method the tree lacks is left with networkx."""
    from types import SimpleNamespace

    from importlib.util import find_spec

    from facerender.backends import _pyrender_uses_only_known_graph_calls

    real = SimpleNamespace(submodule_search_locations=[str(Path(find_spec("pyrender").origin).parent)])
    assert _pyrender_uses_only_known_graph_calls(real)
    (tmp_path / "scene.py").write_text("import networkx as nx\ng = nx.DiGraph()\ng._digraph = g\n"
                                       "self._digraph.predecessors(n)\nnx.shortest_path(g, 1, 2)\n")
    assert not _pyrender_uses_only_known_graph_calls(SimpleNamespace(submodule_search_locations=[str(tmp_path)]))
    assert not _pyrender_uses_only_known_graph_calls(SimpleNamespace(submodule_search_locations=[str(tmp_path / "x")]))
