"""Shared on-disk helpers of datasets/format.py."""


def test_atomic_text_files_get_the_usual_permissions(tmp_path):
    import os

    from h2r.datasets.format import write_json_atomic

    old = os.umask(0o022)
    try:
        write_json_atomic(tmp_path / "m.json", {"a": 1})
    finally:
        os.umask(old)
    assert (tmp_path / "m.json").stat().st_mode & 0o777 == 0o644  # not mkstemp's 0600
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]
