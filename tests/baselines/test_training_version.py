"""A trained baseline's cache entry is only as good as its TRAINING_VERSION: this test holds a hash
of each method's training code, so that changing the code without bumping the version fails.

The hash is of the modules' syntax trees without docstrings (comments and docstrings may change
freely). When it fails: if the change can alter what training learns or how the model dispatches,
bump TRAINING_VERSION in the method's module; either way, set the pin below to the printed value.
"""

from __future__ import annotations

import ast
import hashlib
import sys
from pathlib import Path

import pytest

from modevolve.baselines import full_rl, rl_seq

BASELINES = Path(full_rl.__file__).parent
#: Method -> (its module, the files of its training code, the pinned (version, hash)).
PINS = {
    "full-rl": (full_rl, ("full_rl.py",), (2, "6565239f6613c0ac")),
    "rl-seq": (rl_seq, ("rl_seq.py", "_pointer.py"), (2, "1260508c93f19980")),
}


def code_hash(files: tuple[str, ...]) -> str:
    """sha256 (16 hex digits) of the files' syntax trees, docstrings removed."""
    h = hashlib.sha256()
    for name in files:
        tree = ast.parse((BASELINES / name).read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (
                isinstance(body, list)
                and body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                node.body = body[1:] or [ast.Pass()]  # type: ignore[attr-defined]
        h.update(ast.dump(tree).encode())
    return h.hexdigest()[:16]


@pytest.mark.parametrize("method", sorted(PINS))
def test_training_code_changes_bump_the_training_version(method: str) -> None:
    module, files, (version, digest) = PINS[method]
    got = code_hash(files)
    where = f"src/modevolve/baselines/{files[0]}"
    assert (module.TRAINING_VERSION, got) == (version, digest), (
        f"{method}: the training code ({', '.join(files)}) hashes to {got!r} with "
        f"TRAINING_VERSION {module.TRAINING_VERSION}, pinned {(version, digest)}. If the change "
        f"can alter what is learned or dispatched, bump TRAINING_VERSION in {where} (cached "
        f"models of the old version are then retrained); then set PINS[{method!r}] in "
        f"{__file__} to ({module.TRAINING_VERSION}, {got!r})."
    )


def test_the_hash_ignores_docstrings_but_not_code(tmp_path, monkeypatch) -> None:
    src = '"""Doc."""\n\ndef f(x):\n    """Doc."""\n    return x ** 2  # note\n'
    (tmp_path / "a.py").write_text(src)
    (tmp_path / "b.py").write_text(src.replace("Doc.", "Other words.").replace("note", "n"))
    (tmp_path / "c.py").write_text(src.replace("** 2", "** 3"))
    monkeypatch.setattr(sys.modules[__name__], "BASELINES", tmp_path)
    assert code_hash(("a.py",)) == code_hash(("b.py",)) != code_hash(("c.py",))
