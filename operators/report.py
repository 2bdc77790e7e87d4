"""Running an app action from an operator: its error as an ERROR report, its result as INFO or WARNING."""

import importlib

from ..app import Options
from ..core.errors import ColorizerError


def app(name: str):
    """The module of an action (app/<name>.py), imported when an action first runs: enabling the extension
    imports none of them, nor the MRF, segmentation, database and scipy they bring."""
    return importlib.import_module(f"{__package__.rsplit('.', 1)[0]}.app.{name}")


def options(context, **overrides) -> Options:
    return Options.from_settings(context.scene.fcol, **overrides)


def run(operator, action, *args, **kwargs):
    """(operator return set, Result or None): the action's errors cancel with one clear message."""
    try:
        result = action(*args, **kwargs)
    except ColorizerError as exc:
        operator.report({"ERROR"}, str(exc))
        return {"CANCELLED"}, None
    return finish(operator, result), result


def finish(operator, result) -> set:
    operator.report({"WARNING"} if result.warnings else {"INFO"}, result.summary())
    return {"FINISHED"}
