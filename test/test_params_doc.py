"""The README's parameters table is the one generated from the declared settings."""

import dataclasses

from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.node_config import NodeConfig
from kinhand_ros.params_doc import README, parameters_table, replace_table


def test_readme_holds_the_generated_parameters_table():
    text = README.read_text()
    assert replace_table(text) == text, (
        'README.md is out of date: run python -m kinhand_ros.params_doc --write')


def test_the_table_has_a_row_for_every_setting():
    table = parameters_table()
    for config_type in (CorrectorConfig, NodeConfig):
        for item in dataclasses.fields(config_type):
            assert f'| `{item.name}`' in table, item.name
