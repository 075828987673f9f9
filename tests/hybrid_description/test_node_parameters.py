"""The nodes' parameter tables are built by one helper: the kind comes from the default."""

import pytest

from hybrid_description import NodeParameter, ParameterSpec, node_parameter


@pytest.mark.parametrize(
    "default, kind",
    [
        (True, "bool"),  # a bool is not an integer parameter
        (3, "integer"),
        (0.5, "double"),
        ("vcan0", "string"),
        ([1, 2, 3], "integer[]"),
        ([0.0], "double[]"),
        (["a", "b"], "string[]"),
    ],
)
def test_the_kind_is_that_of_the_default(default, kind):
    p = node_parameter("x", default, "what x is", 0.0, 10.0)
    assert p == NodeParameter(ParameterSpec("x", kind, "what x is", 0.0, 10.0), default)
    assert p.name == "x" and p.spec.element_kind == kind.removesuffix("[]")


def test_a_default_of_another_type_is_refused():
    with pytest.raises(KeyError):
        node_parameter("x", None, "no type")
    with pytest.raises(KeyError):
        node_parameter("x", [(1, 2)], "a list of tuples")
