"""The printed configuration: every value of every bundled paper's configuration file
resolves in its instance file, a printed value equals the file's, and no shared value of
an instance file goes undocumented."""

import pytest

from ocsuite.problems import problems
from ocsuite.problems.configuration import check_coverage, load_configuration
from ocsuite.errors import InputError

FILES = sorted({p.configuration_file() for p in problems().values() if p.configuration_file() is not None})


def test_every_bundled_paper_has_a_configuration_file():
    assert {p.package_dir.name for p in problems().values()} == {f.parent.name for f in FILES}


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.parent.name)
def test_every_shared_value_is_documented(path):
    entries = load_configuration(path)
    assert entries and all(e.source in ("printed", "choice") for e in entries)
    assert all(e.reason for e in entries if e.source == "choice")
    assert check_coverage(path) == []


def _write(tmp_path, entry: str, defaults: str = "x = 2.0"):
    (tmp_path / "f.toml").write_text(f'problem = "p"\n[defaults]\n{defaults}\n')
    path = tmp_path / "configuration.toml"
    path.write_text(f'paper = "P"\n[[entry]]\nfile = "f.toml"\nwhere = "Sec. 1"\nquote = "q"\n{entry}\n')
    return path


def test_a_printed_value_that_differs_from_the_file_is_refused(tmp_path):
    with pytest.raises(InputError, match=r"defaults.x is 2.0 in f.toml, not the printed 3.0"):
        load_configuration(_write(tmp_path, 'key = "defaults.x"\nsource = "printed"\nprinted = 3.0'))
    assert load_configuration(_write(tmp_path, 'key = "defaults.x"\nsource = "printed"\nprinted = 2.0'))[0].value == 2.0


def test_a_choice_needs_its_reason_and_a_key_must_exist(tmp_path):
    with pytest.raises(InputError, match="reason"):
        load_configuration(_write(tmp_path, 'key = "defaults.x"\nsource = "choice"'))
    with pytest.raises(InputError, match="not in the instance file"):
        load_configuration(_write(tmp_path, 'key = "defaults.y"\nsource = "choice"\nreason = "r"'))


def test_an_undocumented_value_is_reported(tmp_path):
    path = _write(tmp_path, 'key = "defaults.x"\nsource = "choice"\nreason = "r"', defaults="x = 2.0\ny = 1.0")
    assert check_coverage(path) == ["f.toml: defaults.y"]
