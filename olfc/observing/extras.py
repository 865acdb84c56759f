"""The optional extras of the observers: `video` (imageio + imageio-ffmpeg) and `viz` (rerun-sdk).

Without an extra the core tools run as usual; asking for `--video` or `--rerun` raises `MissingExtraError`,
which the command-line tools turn into exit code 2 and one line on stderr, before any work starts.
"""

from __future__ import annotations

import importlib

from olfc.errors import ConfigError

__all__ = ["VIDEO_HINT", "VIZ_HINT", "MissingExtraError", "require_rerun", "require_video"]

VIDEO_HINT = "--video needs the video extra: pip install 'olfc[video]'"
VIZ_HINT = "--rerun needs the viz extra: pip install 'olfc[viz]'"


class MissingExtraError(ConfigError):
    """An option needs an optional dependency that is not installed; the message is the install hint."""


def _import(name: str):
    return importlib.import_module(name)


def require_video():
    """The `imageio` module with its ffmpeg plugin usable (`imageio_ffmpeg` ships the ffmpeg binary), or
    `MissingExtraError(VIDEO_HINT)`."""
    try:
        imageio = _import("imageio")
        ffmpeg = _import("imageio_ffmpeg")
        ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        raise MissingExtraError(VIDEO_HINT) from exc
    return imageio


def require_rerun():
    """The `rerun` module (rerun-sdk), or `MissingExtraError(VIZ_HINT)`."""
    try:
        rr = _import("rerun")
        rr.RecordingStream  # noqa: B018 - the SDK, not another package named rerun
    except (ImportError, AttributeError) as exc:
        raise MissingExtraError(VIZ_HINT) from exc
    return rr
