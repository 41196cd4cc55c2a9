"""What a node's ROS parameter is, as plain data: name, default, meaning and range.

The cores own these tables (what a parameter means belongs with what it changes); the nodes declare them
with `nodes.params.declare_all`. Ranges are inclusive; a bool or string parameter has none.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ParameterSpec:
    """One ROS parameter: `low`/`high` bound a number (inclusive); `read_only` ones are fixed at start-up.

    `fixed_because` says why a read-only one is (shown after the description); a `string_array` one has
    no default (unset: None).
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    fixed_because: str = ""
    string_array: bool = False

    @classmethod
    def fixed_at_start(
        cls,
        because: str,
        name: str,
        default: Any,
        description: str,
        low: float | None = None,
        high: float | None = None,
    ) -> ParameterSpec:
        """A parameter read once at the start, for the reason `because`; a None default: a string array, unset."""
        return cls(name, default, description, low, high, fixed_because=because, string_array=default is None)

    @property
    def text(self) -> str:
        """The description a user reads (`ros2 param describe`): with the reason it is read-only."""
        return f"{self.description} (read-only: {self.fixed_because})" if self.fixed_because else self.description
