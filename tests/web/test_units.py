"""Unit tests of the web layer's parts (no server)."""

from __future__ import annotations

import random
import re

import numpy as np
import pytest
import sqlalchemy as sa

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.humans.leaders import check_leaders, enumerate_leader_configs
from lfg.web import db as dbm
from lfg.web.lobby import Lobby, choose_leaders, to_agent_columns
from lfg.web.messages import Hello, Keys, ProtocolError, parse_client
from lfg.web.replay import HeadingScorer, ReplayService, _prune
from lfg.web.robots import make_robot, make_sim_humans, robot_names
from lfg.web.security import TokenBucket, check_admin, hash_token, new_token, same_origin
from lfg.web.settings import Settings, TeamConfig

TOKEN = "A" * 43


def test_parse_valid_messages():
    assert isinstance(parse_client(f'{{"type":"hello","v":1,"token":"{TOKEN}"}}', 1024), Hello)
    k = parse_client('{"type":"keys","seq":3,"held":["up","left"]}', 1024)
    assert isinstance(k, Keys) and k.action() == 3 and k.bits() == 1 + 4
    assert parse_client('{"type":"keys","seq":0,"held":[]}', 1024).action() == 0


@pytest.mark.parametrize(
    ("text", "code"),
    [
        ("not json", "bad_json"),
        ("[1, 2]", "invalid"),
        ('{"type":"keys","seq":"1","held":[]}', "invalid"),  # strict: no string numbers
        ('{"type":"keys","seq":true,"held":[]}', "invalid"),
        ('{"type":"keys","seq":-1,"held":[]}', "invalid"),
        ('{"type":"keys","seq":1,"held":["up","up"]}', "invalid"),
        ('{"type":"keys","seq":1,"held":["jump"]}', "invalid"),
        ('{"type":"keys","seq":1,"held":[],"x":1}', "invalid"),
        ('{"type":"hello","token":"short"}', "invalid"),
        ('{"type":"hello","token":"' + "<script>" * 6 + '"}', "invalid"),
        ('{"type":"nope"}', "invalid"),
        ('{"type":"keys","seq":1,"held":[]}' + " " * 2000, "too_large"),
        ("[" * 5000 + "]" * 5000, "too_large"),
    ],
)
def test_parse_rejects(text, code):
    with pytest.raises(ProtocolError) as e:
        parse_client(text, 1024)
    assert e.value.code == code


def test_tokens_and_admin_check():
    t = new_token()
    assert len(t) >= 43 and t != new_token()
    assert hash_token(t) != t and len(hash_token(t)) == 64
    assert check_admin("Bearer secret-token", "secret-token")
    assert not check_admin("Bearer wrong", "secret-token")
    assert not check_admin(None, "secret-token")
    assert not check_admin("secret-token", "secret-token")
    assert same_origin(None, "127.0.0.1:8000")
    assert same_origin("http://127.0.0.1:8000", "127.0.0.1:8000")
    assert not same_origin("http://evil.example", "127.0.0.1:8000")


def test_token_bucket():
    b = TokenBucket(rate=1.0, burst=3)
    assert [b.take() for _ in range(4)] == [True, True, True, False]


def test_leader_balance_covers_every_configuration_equally():
    configs = enumerate_leader_configs(2, 2)
    counts: dict[int, int] = {}
    rng = random.Random(0)
    for _ in range(3 * len(configs)):
        i, lead = choose_leaders(counts, 2, 2, rng)
        assert (lead == configs[i]).all()
        counts[i] = counts.get(i, 0) + 1
    assert sorted(counts.values()) == [3] * len(configs)
    # Too many humans to enumerate: still valid assignments.
    _, lead = choose_leaders({}, 7, 2, rng)
    check_leaders(lead, 7, 2)


def test_agent_columns_skip_the_robot():
    # Humans 0, 1 and a robot (2); goal columns 2, 3 over humans become 3, 4.
    assert to_agent_columns(np.array([2, 0]), 2, True).tolist() == [3, 0, -1]
    assert to_agent_columns(np.array([2, 0]), 2, False).tolist() == [2, 0]


def test_lobby_order_and_timeout():
    lob = Lobby()
    for pid in (1, 2, 3):
        lob.add("s", pid, object(), now=float(pid))
    team = lob.pop_team("s", 2)
    assert [w.pid for w in team] == [1, 2]
    assert lob.pop_team("s", 2) is None
    assert [w.pid for _, w in lob.expired(now=100.0, timeout=10.0)] == [3]
    assert lob.count("s") == 0


def test_team_and_settings_validation():
    t = TeamConfig(people=1, sim_humans=1, robot="random", n_goals=3)
    assert t.kinds() == ["person", "sim", "robot"]
    cfg = t.game_config()
    assert cfg.n_humans == 2 and cfg.has_robot and cfg.n_goals == 3
    assert TeamConfig.from_dict(t.to_dict()) == t
    for bad in (
        dict(people=0),
        dict(robot="nope"),
        dict(sim_model="nope"),
        dict(game={"n_goals": 3}),
        dict(game={"warp": 1}),
        dict(game={"capture_radius": -1.0}),
    ):
        with pytest.raises(LfgError):
            TeamConfig(**bad)
    with pytest.raises(LfgError):
        Settings(tick_rate=0)
    with pytest.raises(LfgError):
        Settings(default_study="bad id!")
    assert "random" in robot_names() and make_robot("stay") is not None
    assert make_sim_humans("assigned") is not None


def test_schema_created_checked_and_wal(tmp_path):
    url = f"sqlite:///{tmp_path}/x.sqlite"
    d = dbm.Database(url)
    assert d.schema_version() == dbm.SCHEMA_VERSION
    assert d.journal_mode() == "wal"
    with d.engine.begin() as c:
        c.execute(dbm.meta_t.update().values(value=str(dbm.SCHEMA_VERSION + 1)))
    d.close()
    with pytest.raises(LfgError, match="newer"):
        dbm.Database(url)
    with pytest.raises(LfgError, match="no such database"):
        dbm.Database(f"sqlite:///{tmp_path}/missing.sqlite", create=False)
    with pytest.raises(LfgError):
        dbm.Database("mysql://x/y")


def test_sqlite_file_serves_one_process(tmp_path):
    url = f"sqlite:///{tmp_path}/x.sqlite"
    first = dbm.Database(url, exclusive=True)
    with pytest.raises(LfgError, match="in use"):
        dbm.Database(url, exclusive=True)
    first.close()
    dbm.Database(url, exclusive=True).close()


def test_foreign_tables_refused(tmp_path):
    eng = sa.create_engine(f"sqlite:///{tmp_path}/other.sqlite")
    with eng.begin() as c:
        c.exec_driver_sql("CREATE TABLE x (a int)")
    with pytest.raises(LfgError, match="no lfg schema"):
        dbm.Database(f"sqlite:///{tmp_path}/other.sqlite")


def _toy_dataset(t=12) -> Dataset:
    pos = np.zeros((1, t, 2, 2), np.float32)
    pos[0, :, 0, 0] = np.arange(t) + 100  # agent 0 moves right toward goal 0 at x=300
    pos[0, :, 0, 1] = 100
    pos[0, :, 1] = [100, 300]
    return Dataset(
        agent_pos=pos,
        agent_present=np.ones((1, t, 2), bool),
        goal_pos=np.array([[[300, 100], [100, 400]]], np.float32),
        goal_alive=np.ones((1, t, 2), bool),
        leader=np.full((1, t, 2), -1, np.int16),
        action=np.full((1, t, 2), -1, np.int8),
        length=np.array([t], np.int32),
        game_id=np.array([7]),
        is_robot=np.zeros(2, bool),
    )


def test_heading_scorer_is_a_distribution_and_points_ahead():
    ds = _toy_dataset()
    w = HeadingScorer().scores(ds)
    assert w.shape == (1, 12, 2, 4)
    np.testing.assert_allclose(w.sum(-1), 1.0, atol=1e-5)
    assert (w[..., 0, 0] == 0).all() and (w[..., 1, 1] == 0).all()
    assert w[0, -1, 0].argmax() == 2  # agent 0 heads to goal g1 (column 2)
    lead = _prune(w[0].astype(np.float64))
    assert lead.shape == (12, 2) and lead[-1, 0] == 2


def test_replay_degrades_without_a_model(tmp_path):
    svc = ReplayService(models=(str(tmp_path / "missing.eqx"),))
    ds = _toy_dataset()
    out = svc.build(ds, "missing")
    assert out["graph"] is None and "no such model file" in out["graph_message"]
    out = svc.build(ds, "none")
    assert out["graph"] is None and out["graph_message"]
    out = svc.build(ds, "heading")
    assert out["graph"] is not None and len(out["graph"]["leader"]) == 12
    bad = tmp_path / "bad.eqx"
    bad.write_bytes(b"not a model")
    svc = ReplayService(models=(str(bad),))
    out = svc.build(ds, "bad")
    assert out["graph"] is None and out["graph_message"].startswith("No graph")


def test_replay_graph_from_a_saved_model(tmp_path):
    try:
        import jax

        from lfg.model import save_model
        from lfg.model.network import ModelConfig, init_params

        params = init_params(ModelConfig(hidden=8), jax.random.PRNGKey(0))
    except Exception as e:  # the model package is someone else's and may be mid-change
        pytest.skip(f"cannot build a model here: {e}")
    path = save_model(tmp_path / "tiny.eqx", params)
    out = ReplayService(models=(str(path),)).build(_toy_dataset(), "tiny")
    assert out["graph_message"] is None, out["graph_message"]
    w = np.asarray(out["graph"]["w"])
    assert w.shape == (12, 2, 4)
    np.testing.assert_allclose(w.sum(-1), 1.0, atol=2e-3)


def test_the_web_offers_the_planning_registrys_policies_under_the_same_names():
    from lfg.planning import LFGPolicy, policy_names

    assert robot_names() == policy_names()
    assert "to_one_pursuer" in robot_names() and "to_one_player" not in robot_names()
    robot = make_robot("LFG_influential_pursuer", "adversarial", "3p")
    assert isinstance(robot, LFGPolicy) and robot.target_name == "influential"
    # A study stored under the web layer's old name still loads, under the one name.
    assert TeamConfig.from_dict({"robot": "to_one_player"}).robot == "to_one_pursuer"


def test_a_sec_v_task_team_plays_under_the_papers_capture_rule():
    team = TeamConfig(people=3, robot="LFG_closest_pursuer", robot_task="cooperative")
    c = team.game_config()
    assert (c.n_agents, c.capture_count, c.robot_captures) == (4, 2, False)  # n - 2 of n = 4
    free = TeamConfig(people=3, robot="random").game_config()
    assert free.capture_count is None and free.robot_captures  # data collection: unchanged
    with pytest.raises(LfgError, match="robot_task.*adversarial.*cooperative"):
        TeamConfig(robot="LFG_closest_pursuer", robot_task="free")
    with pytest.raises(LfgError, match="model"):
        TeamConfig(robot="LFG_closest_pursuer", robot_task="adversarial", model="no/such.eqx")
    with pytest.raises(LfgError, match="robot.*allowed.*LFG_edge"):
        TeamConfig(robot="to_the_moon")


# ---- the engine's parts (lfg.web.game_factory, stepping, matchmaking, rows) -----------


def test_engine_names_stay_importable_and_step_is_typed():
    import typing

    from lfg.web import game_loop
    from lfg.web.stepping import Stepped

    for name in ("Conn", "Engine", "LiveGame", "TickStats", "make_task", "check_team"):
        assert hasattr(game_loop, name), name
    assert typing.get_type_hints(game_loop.Engine._step)["return"] is Stepped


def test_arrows_map_to_the_games_action_codes():
    from lfg.game.actions import DOWN, LEFT, RIGHT, STAY, UP
    from lfg.web.messages import ARROW_ACTION

    assert ARROW_ACTION == {"up": UP, "down": DOWN, "left": LEFT, "right": RIGHT}
    assert Keys(type="keys", seq=0, held=[]).action() == STAY
    assert Keys(type="keys", seq=1, held=["up", "right"]).action() == RIGHT


def test_make_task_draws_the_robots_task_per_kind():
    import jax

    from lfg.web.game_factory import make_task

    key = jax.random.PRNGKey(0)
    for kind in ("free", "adversarial"):
        t = make_task(TeamConfig(robot="random", robot_task=kind), key)
        assert (t.kind, int(t.optimal_goal[0]), int(t.target_human[0])) == (kind, -1, -1)
    team = TeamConfig(people=3, robot="random", robot_task="cooperative", n_goals=4)
    goals = {int(make_task(team, jax.random.PRNGKey(s)).optimal_goal[0]) for s in range(40)}
    assert goals == {0, 1, 2, 3}
    edge = make_task(TeamConfig(people=2, sim_humans=1, robot="random", robot_task="edge"), key)
    assert 0 <= int(edge.target_human[0]) < 3 and int(edge.optimal_goal[0]) == -1


def test_sec_v_teams_assign_nobody_a_leader():
    from lfg.web.matchmaking import assign_leaders, draw_slots

    rng = random.Random(0)
    _, lead = assign_leaders(
        {}, TeamConfig(people=2, robot="random", robot_task="adversarial"), rng
    )
    assert lead.tolist() == [-1, -1, -1]
    i, lead = assign_leaders({}, TeamConfig(people=2, robot="random"), rng)
    assert i >= 0 and lead[-1] == -1 and (lead[:2] >= 0).all()
    assert sorted(draw_slots(TeamConfig(people=3), rng)) == [0, 1, 2]


def test_a_new_game_steps_into_a_typed_tick_row():
    from lfg.game.actions import RIGHT, STAY
    from lfg.web.game_factory import GameFactory
    from lfg.web.live_game import LiveGame
    from lfg.web.matchmaking import assign_leaders
    from lfg.web.rows import TickRow
    from lfg.web.stepping import step_game

    team = TeamConfig(people=2, max_steps=3)
    _, leader = assign_leaders({}, team, random.Random(1))
    new = GameFactory().new(team, seed=3, humans_leader=leader[: team.n_humans])
    pos0 = np.asarray(new.state.agent_pos[..., 0]).tolist()
    g = LiveGame(
        id=5,
        study="s",
        team=team,
        config=new.config,
        kinds=team.kinds(),
        leader=leader,
        seats={0: 10, 1: 11},
        state=new.state,
        hstate=new.hstate,
        rstate=new.rstate,
        key=new.key,
        humans=None,
        robot=None,
        go_at=0.0,
        pos=pos0,
    )
    g.keys[1] = (RIGHT, 8, 4)  # slot 0 has sent no keys
    row, done, captured = step_game(g, wall=123.0)
    assert isinstance(row, TickRow) and (row.game_id, row.t, row.wall) == (5, 0, 123.0)
    assert row.actions == [STAY, RIGHT] and row.keys == [[0, -1], [8, 4]]
    assert row.pos[1] == [pos0[1][0] + 1, pos0[1][1]] and row.pos[0] == pos0[0]
    assert row.leader == leader.tolist() and g.t == 1 and g.pos == row.pos
    assert not done and not captured
    assert "Move toward your assigned leader" in g.instruction(0)


def test_tick_rows_and_endings_round_trip_through_the_database(tmp_path):
    from lfg.web.rows import Ending, TickRow

    d = dbm.Database(f"sqlite:///{tmp_path}/x.sqlite")
    d.put_study("s", "s", TeamConfig().to_dict())
    a, b = (d.add_participant("s", hash_token(new_token()), None) for _ in range(2))
    gid = d.create_game(
        study_id="s",
        server_id="x",
        config={},
        team={},
        kinds=["person", "person"],
        leader=[2, 0],
        leader_index=0,
        seed=1,
        agent_pos0=[[0.0, 0.0], [1.0, 1.0]],
        goal_pos=[[5.0, 5.0], [9.0, 9.0]],
        tick_rate=15.0,
        task={"kind": "free", "optimal_goal": -1, "target_human": -1},
        seats=[(a, 0), (b, 1)],
    )
    row = TickRow(
        gid, 0, 1.5, [4, 0], [[8, 2], [0, -1]], [[1.0, 0.0], [1.0, 1.0]], [True, True], [2, 0]
    )
    ending = Ending.of(gid, "incomplete", "participant_left", "A teammate left.", left=[b])
    assert ending.credit and ending.left == (b,)
    assert not Ending.of(
        gid, "incomplete", "participant_left", "m", credit_partner_left=False
    ).credit
    assert Ending.of(gid, "complete", "captured", "m", credit_partner_left=False).credit
    codes = d.commit_ticks([row.to_dict()], [ending.to_dict()], [gid])
    (stored,) = d.ticks(gid)
    assert {k: stored[k] for k in row.to_dict()} == row.to_dict()
    assert codes[gid][a]["code"] and not codes[gid][b]["code"]
    assert d.game(gid)["status"] == "incomplete" and d.game(gid)["end_reason"] == "participant_left"
    d.close()


def test_every_page_calls_the_api_through_api_js():
    from importlib import resources

    static = resources.files("lfg.web") / "static"
    for page, script in (("index", "game"), ("admin", "admin"), ("replay", "replay")):
        html = (static / f"{page}.html").read_text()
        srcs = re.findall(r'<script src="/static/([a-z]+)\.js"></script>', html)
        assert srcs == ["draw", "api", script], page  # no inline script (CSP: 'self' only)
        assert html.count("<script") == 3
        js = (static / f"{script}.js").read_text()
        assert "fetch(" not in js and "LFGApi." in js, script
    assert "fetch(" in (static / "api.js").read_text()


def test_teams_of_one_structure_share_a_compile_key_and_their_compiled_step():
    from lfg.web.game_factory import compile_key, new_game
    from lfg.web.stepping import _advance_jit

    base = TeamConfig(people=1, sim_humans=2, sim_model="task", max_steps=5)
    wider = TeamConfig(
        people=1, sim_humans=2, sim_model="task", max_steps=5, game={"body_radius": 5.0}
    )
    assert compile_key(wider) == compile_key(base)
    # Another structure: bodies off, or a count.
    off = TeamConfig(people=1, sim_humans=2, sim_model="task", max_steps=5, game={"body_radius": 0})
    assert compile_key(off) != compile_key(base)
    assert compile_key(TeamConfig(people=1, sim_humans=2, sim_model="task")) != compile_key(base)
    leader = np.full(3, 3)
    new_game(base, 0, leader)
    before = _advance_jit._cache_size()
    new_game(wider, 1, leader)
    assert _advance_jit._cache_size() == before  # the body radius is traced: no new program
