"""Counters of what a run resolves: scenario checks, ControllerConfig builds, model parses."""

from wristdrake.arms import model as arm_model
from wristdrake.control import config as cfg
from wristdrake.scenarios import scenario as scen


def count_resolves(monkeypatch):
    """A dict of counts {"checks", "configs", "parses"} that grows as
    :func:`check_scenario`, ``ControllerConfig(...)`` (its ``__post_init__``, which
    ``dataclasses.replace`` runs too) and :func:`wristdrake.arms.model.add_arm` (the one
    function that parses a model into a plant) are called."""
    n = {"checks": 0, "configs": 0, "parses": 0}

    def counting(module, name, key):
        f = getattr(module, name)

        def counted(*args, **kwargs):
            n[key] += 1
            return f(*args, **kwargs)

        monkeypatch.setattr(module, name, counted)

    counting(scen, "check_scenario", "checks")
    counting(arm_model, "add_arm", "parses")
    post = cfg.ControllerConfig.__post_init__

    def counted_post(self):
        n["configs"] += 1
        post(self)

    monkeypatch.setattr(cfg.ControllerConfig, "__post_init__", counted_post)
    return n


def zero(n):
    for k in n:
        n[k] = 0
