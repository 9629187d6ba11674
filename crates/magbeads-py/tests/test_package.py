"""The installed package: its version is the crate's, and what it exports is documented."""

import re
from pathlib import Path

import magbeads

CRATE = Path(__file__).resolve().parents[1] / "Cargo.toml"


def test_the_version_is_the_crates():
    version = re.search(r'^version = "([^"]+)"', CRATE.read_text(), re.M).group(1)
    assert magbeads.__version__ == version


def test_every_export_has_a_docstring_with_an_example():
    for name in magbeads.__all__:
        if name == "__version__":
            continue
        doc = getattr(magbeads, name).__doc__ or ""
        assert doc.strip(), name
        if callable(getattr(magbeads, name)) and not name.endswith("Error"):
            assert ">>>" in doc, f"{name} has no example"
