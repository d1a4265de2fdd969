"""A released FMU's variables keep their value references in every newer build, and new variables come after
them: tools and saved set-ups that store value references (many do) still find each variable. The reference is
the FMI 2.0 builds as released before the latest variables were added (tests/data/value_references.json)."""
import json
from pathlib import Path

from fmpy import read_model_description

RELEASED = json.loads((Path(__file__).parent / "data" / "value_references.json").read_text())


def test_released_variables_keep_their_value_references(fmu_dir):
    for model, released in RELEASED.items():
        now = {v.name: v.valueReference for v in read_model_description(fmu_dir / f"{model}.fmu").modelVariables}
        assert {name: now.get(name) for name in released} == released, model
        added = [vr for name, vr in now.items() if name not in released]
        assert all(vr > max(released.values()) for vr in added), model
