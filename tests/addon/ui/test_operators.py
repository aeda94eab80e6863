"""The operators' one error wrapper, on a real operator registered in bpy: the user's
errors (the project's ValueErrors, OSErrors, an OperatorError) become one reported message
and a cancelled operator; a programming error goes through to Blender as a traceback."""

# No ``from __future__ import annotations``: bpy reads the test operator's property
# annotation as an object, and ``bpy`` here is a fixture, not a module name to resolve.
import pytest

pytestmark = pytest.mark.blender


@pytest.fixture
def failing_operator(bpy, empty_scene, ext_module):
    """``bpy.ops.lucy.test_fail(error=...)``: an operator whose body raises the error named
    (``""``: none, it finishes), wrapped by :func:`operators.reports_errors`."""
    operators = ext_module("addon.ui.operators")
    errors = {
        "value": ValueError("bad.json: not a tables preset"),
        "os": FileNotFoundError(2, "No such file or directory", "missing.take"),
        "operator": operators.OperatorError(operators.NO_PROFILE),
        "programming": TypeError("unsupported operand"),
    }

    class LUCY_OT_test_fail(bpy.types.Operator):
        bl_idname = "lucy.test_fail"
        bl_label = "Fail On Purpose"

        error: bpy.props.StringProperty()

        @operators.reports_errors
        def execute(self, context):
            if self.error:
                raise errors[self.error]
            return {"FINISHED"}

    bpy.utils.register_class(LUCY_OT_test_fail)
    yield bpy.ops.lucy.test_fail
    bpy.utils.unregister_class(LUCY_OT_test_fail)


def test_a_body_that_succeeds_returns_what_it_returns(failing_operator):
    assert failing_operator() == {"FINISHED"}


@pytest.mark.parametrize(
    ("error", "message"),
    [
        ("value", "bad.json: not a tables preset"),
        ("os", "[Errno 2] No such file or directory: 'missing.take'"),
        ("operator", "no performer profile: start live, calibrate or load one"),
    ],
)
def test_a_users_error_is_reported_once_with_its_own_message(failing_operator, error, message):
    # bpy.ops turns an operator's reported error into a RuntimeError for a script caller
    with pytest.raises(RuntimeError) as raised:
        failing_operator(error=error)
    text = str(raised.value)
    assert text.strip() == f"Error: {message}"
    assert "Traceback" not in text


def test_a_programming_error_goes_through_as_blender_shows_it(failing_operator):
    with pytest.raises(RuntimeError) as raised:
        failing_operator(error="programming")
    text = str(raised.value)
    assert "Traceback" in text and "TypeError: unsupported operand" in text
