"""Figure sets must not write each other's files (ssmr_cli.plotting.outputs)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_cli.errors import ConfigError
from ssmr_cli.plotting.outputs import check_unique_outputs


def test_two_sets_writing_one_file_are_refused() -> None:
    cfg = Path("plot.yaml")
    check_unique_outputs(cfg, [("figures[0]", "f", None, ["f_errors"]),
                               ("figures[1]", "f", None, ["f_states"])])  # one name, two kinds
    with pytest.raises(ConfigError, match=r"plot\.yaml: figures\[1\]: default name 's-trial1' "
                                          r"\(from runs\) makes s-trial1_errors, as figures\[0\] "
                                          r"does; set name:"):
        check_unique_outputs(cfg, [("figures[0]", "s-trial1", "from runs", ["s-trial1_errors"]),
                                   ("figures[1]", "s-trial1", "from runs", ["s-trial1_errors"])])
