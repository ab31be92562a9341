"""`modevolve.optional`: a missing and an installed-but-broken extra are each one clear line."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from modevolve.errors import MissingDependencyError
from modevolve.optional import available, import_failure, import_optional, unusable


@pytest.fixture
def fakes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Three packages on sys.path: one that imports, one whose native library is missing (the
    OSError of a PyTorch wheel cut short) and one that needs a package that is absent."""
    for name, body in {
        "mv_fine": "VALUE = 1\n",
        "mv_broken": "raise OSError('libmv_broken.so: cannot open shared object file')\n",
        "mv_needs": "import mv_absent_dependency\n",
    }.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text(body)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in ("mv_fine", "mv_broken", "mv_needs"):
        sys.modules.pop(name, None)


def test_import_failure_tells_missing_from_broken(fakes: Path) -> None:
    assert import_failure("mv_fine") is None and available("mv_fine")
    assert import_failure("mv_not_there") == "not installed"
    assert import_failure("mv_not_there.sub") == "not installed"
    broken = import_failure("mv_broken")
    assert broken == (
        "installed but does not import: OSError: libmv_broken.so: cannot open shared object file"
    )
    assert not available("mv_broken")
    # a missing dependency of an installed package is a broken install, not a missing one
    assert import_failure("mv_needs") == (
        "installed but does not import: ModuleNotFoundError: No module named 'mv_absent_dependency'"
    )


def test_messages_name_the_command_that_fixes_it(fakes: Path) -> None:
    assert unusable("mv_fine", "X needs fine", "pip install fine") is None
    assert import_optional("mv_fine", "X needs fine", "pip install fine").VALUE == 1
    assert unusable("mv_not_there", "X needs it", "pip install 'modevolve[it]'") == (
        "X needs it, which is not installed: pip install 'modevolve[it]'"
    )
    with pytest.raises(MissingDependencyError) as e:
        import_optional("mv_broken", "X needs broken", "pip install broken")
    assert str(e.value) == (
        "X needs broken, which is installed but does not import: OSError: libmv_broken.so: "
        "cannot open shared object file; reinstall it: pip install --force-reinstall mv_broken"
    )
    assert isinstance(e.value, ImportError)  # callers that catch ImportError still do
