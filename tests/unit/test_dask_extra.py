"""The Dask extra is optional: without it, Dask execution fails in one clear line."""

from __future__ import annotations

import sys

import pytest

from evride.errors import ParameterError
from evride.optimize.distributed import dask_client, require_distributed


def test_missing_distributed_gives_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    # A None entry in sys.modules makes `import distributed` raise ImportError.
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ParameterError) as info:
        require_distributed()
    msg = str(info.value)
    assert "\n" not in msg
    assert "pip install 'evride[dask]'" in msg
    with pytest.raises(ParameterError, match=r"evride\[dask\]"), dask_client(n_workers=1):
        pass


def test_present_distributed_passes() -> None:
    pytest.importorskip("distributed")
    require_distributed()
