"""``__all__`` of the rig and model packages names every module, and every name exists."""

import importlib
import pkgutil

import pytest


@pytest.mark.parametrize("package", ["beamrig.rig", "beamrig.model"])
def test_all_lists_the_modules_and_their_public_names_exist(package):
    pkg = importlib.import_module(package)
    modules = sorted(m.name for m in pkgutil.iter_modules(pkg.__path__))
    assert sorted(pkg.__all__) == modules
    for name in modules:
        module = importlib.import_module(f"{package}.{name}")
        assert isinstance(getattr(module, "__all__", None), list), f"{package}.{name} declares no __all__"
        for public in module.__all__:
            assert hasattr(module, public), f"{package}.{name}.__all__ names {public!r}"
