"""A scene's ``channels``: one transfer function per channel of a multi-channel volume."""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

from ._transfer import TransferFunction

CHANNEL_KEYS = ("transfer_function", "visible", "name", "source", "channel")


def _transfer_dict(tf: Any) -> Dict[str, Any]:
    if isinstance(tf, TransferFunction):
        return tf.to_dict()
    if isinstance(tf, str):
        return {"preset": tf}
    if isinstance(tf, dict):
        return dict(tf)
    raise TypeError(f"a channel's transfer function must be a TransferFunction, a preset name or a dict, not {type(tf).__name__}")


def channel_dict(entry: Any, index: int) -> Dict[str, Any]:
    """One ``channels`` entry from a TransferFunction, a preset name, or a dict of the scene
    key (``transfer_function``, ``visible``, ``name``, ``source``, ``channel``)."""
    if isinstance(entry, dict) and "transfer_function" in entry:
        unknown = set(entry) - set(CHANNEL_KEYS)
        if unknown:
            raise ValueError(f"channels[{index}]: unknown key(s) {sorted(unknown)} (known: {', '.join(CHANNEL_KEYS)})")
        out = dict(entry)
        out["transfer_function"] = _transfer_dict(entry["transfer_function"])
        return out
    return {"transfer_function": _transfer_dict(entry)}


def channels_section(channels: Optional[Sequence[Any]]) -> Optional[List[Dict[str, Any]]]:
    """The scene's ``channels`` section from what ``channels=`` was given (``None``: none)."""
    if channels is None:
        return None
    if isinstance(channels, (str, dict, TransferFunction)):
        raise TypeError("channels must be a sequence with one entry per channel")
    return [channel_dict(c, i) for i, c in enumerate(channels)]
