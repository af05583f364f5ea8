import numpy as np
import pytest

from v2gctl.errors import PluginError
from v2gctl.hubs import PAPER_FIVE_HUBS as PAPER_FIVE
from v2gctl.simulation import DaySimulator, Scenario

# The paper's no-control baseline (Tables I and II): Mean, Min, Max, violation hours.
PAPER_BASELINE = {"mild": (0.963, 0.907, 1.048, 13), "aggressive": (0.883, 0.807, 1.017, 17)}


@pytest.mark.parametrize("profile", ["mild", "aggressive"])
@pytest.mark.parametrize("hubs", [("890",), PAPER_FIVE])
def test_baseline_reproduces_paper(profile, hubs):
    sim = DaySimulator(Scenario(profile=profile, hubs=hubs, ev_constraints=False))
    s = sim.run(sim.make_controller("none"), name="none").summary
    mean, vmin, vmax, hours = PAPER_BASELINE[profile]
    assert s["mean"] == pytest.approx(mean, abs=0.002)
    assert s["min"] == pytest.approx(vmin, abs=0.002)
    assert s["max"] == pytest.approx(vmax, abs=0.002)
    assert s["violation_hours"] == hours


def test_result_shapes_and_idle_hubs():
    sim = DaySimulator(Scenario(hubs=PAPER_FIVE, ev_constraints=False))
    result = sim.run(sim.make_controller("none"))
    assert len(result.hourly) == 24 * 5
    assert result.voltages.shape == (24, 95)
    assert np.allclose(result.hourly["p_grid_kw"], 0, atol=1e-6)
    hour14 = result.hourly[result.hourly["hour"] == 14].iloc[0]
    assert hour14["feeder_mean_pu"] == pytest.approx(result.voltages.loc[14].mean())
    assert result.summary["worst_bus"] == "890"


class FullOutput:
    """A minimal third-party style controller: every hub at full P and Q."""

    closed_loop = False

    def __init__(self, context, **options):
        self.n = context.n_hubs

    def reset(self, seed=None):
        pass

    def act(self, observation):
        return np.ones((self.n, 2)) * 2.0  # out of range on purpose: must be clipped


def test_actions_clipped_and_window_respected():
    sim = DaySimulator(Scenario(hubs=("890",), ev_constraints=False, hub_vminpu=0.5))
    result = sim.run(FullOutput(sim.context()), name="full")
    active = result.hourly[result.hourly["v2g_active"]]
    idle = result.hourly[~result.hourly["v2g_active"]]
    assert np.allclose(active["p_set_kw"], 500) and np.allclose(active["q_set_kvar"], 400)
    assert np.allclose(idle["p_grid_kw"], 0, atol=1e-6)
    # At λ = 1.5 (hour 14), one hub at full output: FACTS.md gives a mean of 0.9462.
    assert result.voltages.loc[14].mean() == pytest.approx(0.9462, abs=1e-3)


class BadShape(FullOutput):
    def act(self, observation):
        return np.ones(7)


def test_bad_controller_output_is_a_clear_error():
    sim = DaySimulator(Scenario(ev_constraints=False))
    with pytest.raises(PluginError, match=r"shape \(7,\); expected a real array of shape \(1, 2\)"):
        sim.run(BadShape(sim.context()))


def test_second_feeder_end_to_end():
    sim = DaySimulator(Scenario(feeder="ieee34mod2", hubs=PAPER_FIVE, ev_constraints=False))
    baseline = sim.run(sim.make_controller("none")).summary
    supported = sim.run(FullOutput(sim.context())).summary
    assert baseline["violation_hours"] > 0
    assert supported["mean"] > baseline["mean"] + 0.02
    assert supported["worst_bus"] in sim.engine.bus_names


def test_two_simulators_give_identical_days():
    days = []
    for _ in range(2):
        sim = DaySimulator(Scenario(ev_constraints=False))
        days.append(sim.run(FullOutput(sim.context())))
    assert days[0].hourly.equals(days[1].hourly)
    assert days[0].voltages.equals(days[1].voltages)


def test_a_reused_simulator_gives_a_fresh_simulators_numbers():
    scenario = Scenario(hubs=PAPER_FIVE, profile="aggressive", ev_constraints=False)
    reused = DaySimulator(scenario)
    reused.run(reused.make_controller("droop"))  # leaves the engine in another state
    again = reused.run(FullOutput(reused.context()))
    fresh_sim = DaySimulator(scenario)
    fresh = fresh_sim.run(FullOutput(fresh_sim.context()))
    assert np.array_equal(again.voltage_matrix, fresh.voltage_matrix)


@pytest.mark.parametrize("ev", [True, False])
def test_columns_read_after_later_days_are_the_days_own(ev):
    """A day's columns are assembled when first read, from its own arrays and a copy of the
    supply's day: reading them after other days ran (another controller, a next day) gives
    what reading them at once gives, bit for bit; copies and pickles carry them."""
    import copy
    import pickle

    scenario = Scenario(hubs=PAPER_FIVE, ev_constraints=ev, participation_noise=0.1, seed=2)

    def columns_at_once(name: str) -> dict:
        sim = DaySimulator(scenario)
        return sim.run(sim.make_controller(name), name=name).columns

    sim = DaySimulator(scenario)
    droop = sim.run(sim.make_controller("droop"), name="droop")
    none = sim.run(sim.make_controller("none"), name="none")
    later = list(sim.iter_days(sim.make_controller("none"), 2))
    assert "columns" not in droop.__dict__  # not built yet
    for result, name in ((droop, "droop"), (none, "none"), (later[0], "none")):
        expected = columns_at_once(name)
        for got in (result.columns, pickle.loads(pickle.dumps(result)).columns):
            assert list(got) == list(expected)
            for key, values in expected.items():
                a, b = np.asarray(got[key]), np.asarray(values)
                same = a.tolist() == b.tolist() if a.dtype == object else a.tobytes() == b.tobytes()
                assert a.dtype == b.dtype and a.shape == b.shape and same, key
    assert copy.deepcopy(none).columns.keys() == none.columns.keys()
    assert "columns" in sim.run_days(sim.make_controller("none"), 2)[0].__dict__
    fresh = sim.run(sim.make_controller("none"), name="none")
    with pytest.raises(ValueError, match="read-only"):  # the hub voltages are built from it
        fresh.voltage_matrix[0, 0] = 0.5


def test_step_observation_hub_voltages_on_first_read():
    """A control step's hub voltages are computed when first read: the same bits as the
    simulator's product, read-only, and copies, pickles and replace() carry them."""
    import dataclasses
    import pickle

    sim = DaySimulator(Scenario(hubs=PAPER_FIVE, ev_constraints=False))
    seen = []

    class Recorder(FullOutput):
        def act(self, observation):
            seen.append(observation)
            return super().act(observation)

    sim.run(Recorder(sim.context()))
    obs = seen[3]
    assert "hub_voltages_pu" not in obs.__dict__
    copied = pickle.loads(pickle.dumps(obs))
    hub_v = obs.hub_voltages_pu
    assert hub_v.tobytes() == sim.hub_voltages(obs.node_voltages_pu).tobytes()
    assert not hub_v.flags.writeable
    assert copied.hub_voltages_pu.tobytes() == hub_v.tobytes()
    replaced = dataclasses.replace(seen[4], iteration=7)
    assert replaced.hub_voltages_pu.tobytes() == seen[4].hub_voltages_pu.tobytes()
    assert replaced.iteration == 7 and "hub_voltages_pu" in replaced.__dict__
