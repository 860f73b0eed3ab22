"""campaign.csv: written whole, read back to the same keys, rows of removed folders dropped."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_cli.campaign.grid import ItemKey
from ssmr_cli.campaign.index import CampaignIndex
from ssmr_cli.errors import DataError


@pytest.mark.parametrize("value", [0.5, 2, True, None, "paper", "1.0", "null", "a,b"])
def test_swept_values_read_back_as_written(tmp_path: Path, value: object) -> None:
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "run.yaml").write_text("name: r\n")
    key = ItemKey("bow", "smc", "none", "grass", 3, 1,
                  (("controller.gains.preset", value), ("controller.gains.k1", 1.5)),
                  "0123456789abcdef")  # fmt: skip
    index = CampaignIndex(tmp_path)
    index.record(key, "r", "completed", 0, "a message\non two lines")
    index.write()
    again = CampaignIndex.load(tmp_path)
    (entry,) = again.entries.values()
    assert entry.key == key
    assert again.done(key)


def test_a_row_whose_folder_was_removed_is_dropped(tmp_path: Path) -> None:
    key = ItemKey("bow", "smc", "none", "grass", 3, 1, (), "0123456789abcdef")
    index = CampaignIndex(tmp_path)
    index.record(key, "gone", "completed", 0, "")
    index.write()
    assert CampaignIndex.load(tmp_path).entries == {}


def test_an_unreadable_index_is_a_data_error(tmp_path: Path) -> None:
    (tmp_path / "campaign.csv").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(DataError, match=r"campaign\.csv: cannot read the campaign index"):
        CampaignIndex.load(tmp_path)
