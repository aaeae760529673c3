"""The cost benchmark runs and reports every compensator (on a tiny preset)."""

from latcoop.bench import compensator_cost as cost


def test_cost_command_prints_every_compensator(monkeypatch, capsys):
    monkeypatch.setitem(cost.PRESETS, "cpu", (8, 8, {"hidden": 4, "scales": 2, "modulation_hidden": 4}))
    cost.main(["--preset", "cpu", "--repeats", "1", "--links", "2", "--tau", "2", "--boxes", "4"])
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[2] for line in lines[2:]]
    assert names == ["none", "ve", "fase", "syncnet", "direct", "syncnet_direct", "bev_flow", "kalman"]
    params = {line.split()[2]: int(line.split()[3].replace(",", "")) for line in lines[2:]}
    assert (
        params["none"] == 0
        and params["kalman"] == 0
        and 0 < params["ve"] < params["fase"] < params["syncnet"]
        and 0 < params["direct"] < params["syncnet_direct"]
        and 0 < params["bev_flow"]
    )
