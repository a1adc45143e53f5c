"""Located YAML loading: every problem names file, line and column."""

import pydantic
import pytest

from iauv.errors import ConfigError
from iauv.yamlsrc import parse_yaml, validate


class Model(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")
    a: int
    b: list[float] = []


def load(text):
    return validate(Model, parse_yaml(text, "f.yaml", error=ConfigError), error=ConfigError)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a: 1\nb: [1, x]\n", "f.yaml:2:8: 'b.1': Input should be a valid number"),
        ("a: 1\nc: 2\n", "f.yaml:2:1: unknown key 'c'"),
        ("b: []\n", "f.yaml:1:1: missing required key 'a'"),
        ("", "f.yaml:1:1: the file is empty"),
        ("- 1\n", "f.yaml:1:1: expected a mapping at the top of the file, got list"),
        ("a: [1\n", "f.yaml:2:1: invalid YAML"),
        ("a: 1\na: 2\n", "f.yaml:2:1: duplicate key 'a'"),
        ("a: !!python/object:os.system ls\n", "f.yaml:1:4: invalid YAML"),
        ("a: !!python/object:os.system {}\n", "f.yaml:1:4: invalid YAML: tag"),
        ("a: !custom [1, 2]\n", "f.yaml:1:4: invalid YAML: tag"),
    ],
)
def test_bad_yaml_gives_one_located_line(text, expected):
    with pytest.raises(ConfigError) as info:
        load(text)
    message = str(info.value)
    assert message.startswith(expected)
    assert "\n" not in message


def test_good_yaml_validates_and_keeps_marks():
    doc = parse_yaml("a: 3\nb:\n  - 1.5\n  - 2\n", "f.yaml")
    assert validate(Model, doc).b == [1.5, 2.0]
    assert doc.mark(("b", 1)) == (4, 5)
