"""The base of every scenario section: unknown keys are errors, assignments are validated."""

from pydantic import BaseModel, ConfigDict


class Section(BaseModel):
    """A scenario section (pydantic): ``extra="forbid"``, so a misspelt key is refused by name;
    ``allow_inf_nan=False``, so an infinite or NaN number is refused by name too."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False, allow_inf_nan=False)
