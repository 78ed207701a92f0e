"""Files: YAML errors name the file, and an atomic write that fails half-way leaves the old file."""
import errno
import os

import pytest

from ibvs_core import files
from ibvs_core.errors import IbvsInputError
from ibvs_core.files import read_yaml_mapping, write_atomically


def test_a_write_that_fails_after_the_data_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "setpoint.yaml"
    write_atomically(path, "features: old\n")
    written = []

    def full_disk(descriptor):
        written.append(os.fstat(descriptor).st_size)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space left"):
        write_atomically(path, "features: new and much longer\n")
    assert written and written[0] > 0, "the failure came after the data reached the temporary file"
    assert path.read_text() == "features: old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["setpoint.yaml"], "no temporary file left behind"


def test_yaml_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(IbvsInputError, match="bad.yaml"):
        read_yaml_mapping(bad, IbvsInputError, "test file")
    bad.write_text("- a list\n")
    with pytest.raises(IbvsInputError, match="bad.yaml"):
        read_yaml_mapping(bad, IbvsInputError, "test file")
