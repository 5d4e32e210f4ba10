"""The notebook-facing names of ``scdepth_mini`` (DESIGN.md's API contract) resolve."""
import importlib
import subprocess
import sys

import pytest

import scdepth_mini


@pytest.mark.parametrize("name", sorted(scdepth_mini._LAZY))
def test_lazy_name_is_the_defining_object(name):
    module = importlib.import_module(scdepth_mini._LAZY[name])
    assert getattr(scdepth_mini, name) is getattr(module, name)
    assert name in dir(scdepth_mini)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        scdepth_mini.nope  # noqa: B018


def test_import_does_not_load_opencv_or_skimage():
    code = "import sys, scdepth_mini; print('cv2' in sys.modules, 'skimage' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
