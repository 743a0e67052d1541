"""The generated fused kernel is current, and its lane layout is consistent."""

from __future__ import annotations

import ast

from evride.suspension import _codegen, _lanes


def test_checked_in_kernel_is_what_the_generator_writes() -> None:
    # A stale _fused.py would run arithmetic that no longer matches the generator (and the
    # staged reference it reproduces): regenerate with `python -m evride.suspension._codegen`.
    assert _codegen.TARGET.read_text(encoding="utf-8") == _codegen.generate()
    assert _codegen.main(["--check"]) == 0


def test_sections_match_the_iso_filters() -> None:
    # The generated filter code unrolls exactly these section counts at every step size.
    from evride.comfort import weighting_sos

    for dt in (2.5e-4, 5e-4, 1e-3, 2e-3, 5e-3):
        assert weighting_sos("Wk", dt).shape[0] == _lanes.SOS_K
        assert weighting_sos("We", dt).shape[0] == _lanes.SOS_E


def test_no_lane_loop_reassigns_a_chunk_constant() -> None:
    # The generated function is one scope: a lane loop that assigns a name of the preamble
    # (say the power limit's a2) silently changes that constant for every later stage.
    fn = next(n for n in ast.parse(_codegen.generate()).body if isinstance(n, ast.FunctionDef))

    def stores(node: ast.AST) -> set[str]:
        return {n.id for n in ast.walk(node)
                if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}

    preamble = set().union(*(stores(s) for s in fn.body if not isinstance(s, ast.For)))
    lanes = set().union(*(stores(n) for n in ast.walk(fn) if isinstance(n, ast.For)
                          and isinstance(n.target, ast.Name) and n.target.id == "l"))
    assert preamble, "no preamble found"
    assert not preamble & lanes, sorted(preamble & lanes)
