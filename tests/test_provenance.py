"""The one sha256 and version lookup every recorded file uses."""

from __future__ import annotations

from importlib import metadata

from pegg.provenance import pegg_version, sha256_of

ABC = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"  # FIPS 180-2's "abc"


def test_sha256_of_a_file_and_of_its_bytes_is_the_standard_digest(tmp_path):
    path = tmp_path / "abc.bin"
    path.write_bytes(b"abc")
    assert sha256_of(path) == sha256_of(str(path)) == sha256_of(b"abc") == ABC


def test_sha256_of_a_file_larger_than_one_block_covers_every_block(tmp_path):
    path = tmp_path / "big.bin"
    data = bytes(range(256)) * 5000  # 1.28 MB, two 1 MiB blocks
    path.write_bytes(data)
    assert sha256_of(path) == sha256_of(data) != sha256_of(data[: 1 << 20])


def test_pegg_version_is_the_installed_distribution_or_unknown(monkeypatch):
    assert pegg_version() == metadata.version("pegg")

    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    assert pegg_version() == "unknown"
