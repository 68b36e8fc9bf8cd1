"""A DANDI-organised folder of NWB files, arranged by the DANDI client itself.

:func:`organise` moves NWB files written by :func:`neurorat.exchange.nwb.write_nwb` into a
Dandiset folder: it writes ``dandiset.yaml`` (when missing) and lets ``dandi organize``
(``dandi.organize.organize``) name and place every file from its metadata,
``sub-<subject_id>/sub-<subject_id>[_ses-<session_id>]_<modality>.nwb``; ``dandi validate DIR``
then checks the folder. Needs the ``dandi`` package (the ``exchange`` extra).
"""

from __future__ import annotations

import shutil
from pathlib import Path

DANDISET_YAML = """\
# A Dandiset written by neurorat (`neurorat export --dandi`); fill in before an upload.
identifier: DANDI:000000
name: {name}
description: {description}
"""


def organise(files, dandiset, source_attrs=None) -> list[Path]:
    """Arrange ``files`` (NWB) in the Dandiset folder ``dandiset`` with ``dandi organize``
    (the files are moved); returns the NWB files of the Dandiset that came from them."""
    from dandi.organize import FileOperationMode, organize

    dandiset = Path(dandiset)
    dandiset.mkdir(parents=True, exist_ok=True)
    yaml = dandiset / "dandiset.yaml"
    if not yaml.exists():
        attrs = source_attrs or {}
        command = str(attrs.get("command_line", "a neurorat recording"))
        yaml.write_text(
            DANDISET_YAML.format(
                name="neurorat simulation", description=f"exported from {command!r}"
            )
        )
    before = set(dandiset.rglob("sub-*/*.nwb"))
    files = [Path(f) for f in files]
    organize(
        [str(f) for f in files], dandiset_path=str(dandiset), files_mode=FileOperationMode.MOVE
    )
    staging = {f.parent for f in files}
    for folder in staging:
        if folder.exists() and folder != dandiset and not any(folder.iterdir()):
            shutil.rmtree(folder)
    return sorted(set(dandiset.rglob("sub-*/*.nwb")) - before) or sorted(before)
