"""The diagnostics registry (rve.diagnostics.registry): a registered name is tracked like a built-in one."""

from types import SimpleNamespace

import numpy as np
import pytest

from rve import diagnostics as D
from rve.diagnostics.registry import REGISTRY


def _stub_cell(n_contacts):
    contacts = SimpleNamespace(n=n_contacts, normal=np.tile([1.0, 0.0], (n_contacts, 1)))
    sim = SimpleNamespace(state=SimpleNamespace(dim=2), time=0.0, contacts=lambda fresh=True: contacts)
    return SimpleNamespace(sim=sim, strain=np.zeros(3))


def test_a_registered_diagnostic_is_evaluated_and_refused_where_undefined():
    name = "contact_count_for_test"

    @D.register(name, ("contact_count", "normal_x_sum"), dims=(2,))
    def _count(ev):
        c = ev.contacts
        return {"contact_count": c.n, "normal_x_sum": float(c.normal[:, 0].sum())}

    try:
        assert name in D.names() and name in D.names(2) and name not in D.names(3)
        assert name not in D.NAMES  # the built-in snapshot
        tr = D.DiagnosticsTracker([name], dim=2)
        assert tr.outputs == ("contact_count", "normal_x_sum")
        assert tr.evaluate(_stub_cell(7)) == {"contact_count": 7.0, "normal_x_sum": 7.0}
        with pytest.raises(ValueError, match=f"'{name}' is defined in 2D only"):
            D.DiagnosticsTracker([name], dim=3)
        with pytest.raises(ValueError, match="registered already"):
            D.register(name, ("x",))
    finally:
        REGISTRY.pop(name)
    assert name not in D.names()


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"name": "not an identifier", "outputs": ("x",)}, "identifier"),
        ({"name": "friction_angle", "outputs": ("x",)}, "registered already"),
        ({"name": "fresh_name", "outputs": ()}, "outputs"),
        ({"name": "fresh_name", "outputs": ("x",), "needs": ("velocity",)}, "needs"),
        ({"name": "fresh_name", "outputs": ("x",), "dims": (1,)}, "dims"),
    ],
)
def test_register_refuses_bad_declarations(kwargs, word):
    with pytest.raises(ValueError, match=word):
        D.register(**kwargs)
    assert "fresh_name" not in REGISTRY
