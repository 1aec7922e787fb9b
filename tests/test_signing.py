"""Signing key files: formats and the permission rule shared by the runtime and the plant."""

import hashlib

import pytest

from offboard_fxt.errors import UserError
from offboard_fxt.signing import load_signing_key

KEY = bytes(range(32))


@pytest.mark.parametrize("content,expected", [
    (KEY, KEY),                                         # 32 raw bytes
    (KEY.hex().encode() + b"\n", KEY),                  # 64 hex characters
    (b"correct horse\n", hashlib.sha256(b"correct horse").digest()),  # passphrase (MAVProxy)
])
def test_key_formats(tmp_path, content, expected):
    f = tmp_path / "k"
    f.write_bytes(content)
    f.chmod(0o600)
    assert load_signing_key(str(f)) == expected


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o660, 0o602])
def test_a_key_other_users_can_read_or_write_is_refused_in_one_line(tmp_path, mode):
    # GIVEN a key file with group or other permissions THEN it is refused, naming the fix
    f = tmp_path / "k"
    f.write_bytes(KEY)
    f.chmod(mode)
    with pytest.raises(UserError, match=r"permissions .*chmod 600") as exc:
        load_signing_key(str(f))
    assert "\n" not in str(exc.value)


def test_missing_and_empty_key_files_are_clean_errors(tmp_path):
    with pytest.raises(UserError, match="cannot read"):
        load_signing_key(str(tmp_path / "nope"))
    f = tmp_path / "empty"
    f.write_bytes(b"  \n")
    f.chmod(0o600)
    with pytest.raises(UserError, match="empty"):
        load_signing_key(str(f))
