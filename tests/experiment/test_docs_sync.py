"""docs/experiments.md is generated from the schema, and every field says its unit."""

import pathlib

from pydantic import BaseModel

from torquelab.experiment import _schema as S
from torquelab.experiment._docs import schema_markdown

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_docs_page_equals_the_generated_one():
    page = (ROOT / "docs" / "experiments.md").read_text()
    assert page == schema_markdown(), ("docs/experiments.md is stale: regenerate it with python -c "
                                       "'from torquelab.experiment._docs import schema_markdown; "
                                       "print(schema_markdown(), end=\"\")' > docs/experiments.md")


def _blocks():
    seen, stack = [], [S.Experiment, *S.REFERENCE_BLOCKS, *S.DISTURBANCE_BLOCKS]
    while stack:
        cls = stack.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for f in cls.model_fields.values():
            for sub in (S.RobotBlock, S.ActuatorBlock, S.PayloadBlock, S.ModelBlock, S.InitialBlock,
                        S.ControllerBlock, S.IntegratorBlock, S.MeasurementBlock):
                if sub.__name__ in str(f.annotation):
                    stack.append(sub)
    return seen


def test_every_field_has_a_description_ending_in_its_unit():
    blocks = _blocks()
    assert len(blocks) >= 17
    for cls in blocks:
        assert issubclass(cls, BaseModel)
        for name, field in cls.model_fields.items():
            text = field.description or ""
            assert text.endswith("]") and "[" in text, f"{cls.__name__}.{name}: {text!r}"
            assert f"`{name}`" in schema_markdown()


def test_every_block_but_the_controller_rejects_unknown_fields():
    for cls in _blocks():
        expected = "allow" if cls is S.ControllerBlock else "forbid"  # the controller checks its own
        assert cls.model_config["extra"] == expected, cls.__name__
