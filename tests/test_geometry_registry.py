import pytest

from flyaq.geometry import registry
from flyaq.geometry.cover import cover
from flyaq.geometry.divide import divide


def test_defaults_registered():
    assert registry.get("divide") is divide
    assert registry.get("cover", "default") is cover
    assert registry.get("cover", "boustrophedon") is cover
    assert "layered-visibility-graph" in registry.names("appr")


def test_unknown_name_lists_known():
    with pytest.raises(KeyError) as e:
        registry.get("cover", "nope")
    assert "boustrophedon" in str(e.value) and "default" in str(e.value)
    with pytest.raises(KeyError):
        registry.get("fly", "default")


def test_extension_swaps_algorithm():
    old = registry.get("cover", "default")
    reg = registry.registration("cover", "default")
    try:
        @registry.register("cover", "default")
        def mine(start, zone, d, *, heading=None):
            return "mine"
        assert registry.get("cover")(None, None, 1.0) == "mine"
    finally:  # put the default back whole (its options and fix-ups), or later tests in this worker lose them
        registry.register("cover", "default", accepts=reg.accepts, pre=reg.pre, post=reg.post)(old)
    assert registry.get("cover") is old
    assert registry.registration("cover", "default") == reg
