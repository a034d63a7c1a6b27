"""The example model plug-in (examples/towed_wheel) for tests: its source directory, and its
package imported from the source tree without installing or registering it."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

__all__ = ["EXAMPLE_DIR", "PACKAGE", "example_package"]

#: Source tree of the example plug-in package (its own pyproject.toml).
EXAMPLE_DIR = Path(__file__).resolve().parents[2] / "examples" / "towed_wheel"
#: Import name of its package.
PACKAGE = "shimmy_towed_wheel"


def example_package() -> ModuleType:
    """The example package from :data:`EXAMPLE_DIR`. sys.path is left alone, so no build
    metadata in the source tree can register it as an installed plug-in in this process."""
    if PACKAGE in sys.modules:
        return sys.modules[PACKAGE]
    src = EXAMPLE_DIR / PACKAGE
    spec = importlib.util.spec_from_file_location(
        PACKAGE, src / "__init__.py", submodule_search_locations=[str(src)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[PACKAGE] = module
    spec.loader.exec_module(module)
    return module
