"""The planner's one error type."""


class PlanningError(ValueError):
    """Bad planner input or an unreachable start; the message says which."""
