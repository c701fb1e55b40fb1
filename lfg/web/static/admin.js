// Admin page: studies, games, completion, export. Everything from the server is shown
// with textContent (never parsed as HTML): names and ids are user-supplied.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  $("token").value = LFGApi.savedToken();
  const api = LFGApi.admin(() => $("token").value);

  function banner(text, kind) {
    $("banner").className = "banner " + (text ? kind || "error" : "hidden");
    $("banner").textContent = text || "";
  }

  function fill(tbody, rows) {
    tbody.replaceChildren();
    for (const cells of rows) {
      const tr = document.createElement("tr");
      for (const c of cells) {
        const td = document.createElement("td");
        if (c instanceof Node) td.appendChild(c);
        else td.textContent = c === null || c === undefined ? "" : String(c);
        tr.appendChild(td);
      }
      tbody.appendChild(tr);
    }
  }

  const counts = (o) =>
    Object.entries(o || {})
      .map(([k, v]) => `${v} ${k}`)
      .join(", ") || "0";

  async function refresh() {
    try {
      const [studies, games, people, stats, options] = await Promise.all([
        api.studies(),
        api.games(),
        api.participants(),
        api.stats(),
        api.options(),
      ]);
      if (stats.tick_rate) tickMs = 1000 / stats.tick_rate;
      await refreshLive();
      $("robots").replaceChildren(
        ...options.robots.map((r) => {
          const o = document.createElement("option");
          o.value = r.name;
          o.label = `${r.name} (${r.tasks.join(", ")})`;
          return o;
        }),
      );
      fill(
        $("studies"),
        studies.map((s) => {
          const t = s.team;
          const a = document.createElement("a");
          a.href = "/?study=" + encodeURIComponent(s.id);
          a.textContent = a.href;
          const team =
            `${t.people} people` +
            (t.sim_humans ? ` + ${t.sim_humans} ${t.sim_model}` : "") +
            (t.robot ? ` + robot (${t.robot}, ${t.robot_task} task)` : "") +
            `, ${t.n_goals} goals, ${t.max_steps} steps`;
          return [s.id, s.name, team, counts(s.games), counts(s.participants), a];
        }),
      );
      const sel = $("export-study");
      const keep = sel.value;
      sel.replaceChildren();
      const all = document.createElement("option");
      all.value = "";
      all.textContent = "all";
      sel.appendChild(all);
      for (const s of studies) {
        const o = document.createElement("option");
        o.value = s.id;
        o.textContent = s.id;
        sel.appendChild(o);
      }
      sel.value = keep;
      fill(
        $("games"),
        games.map((g) => [
          g.id,
          g.study_id,
          g.status,
          g.end_reason,
          g.kinds.join(", "),
          JSON.stringify(g.leader),
          g.ticks,
        ]),
      );
      fill(
        $("participants"),
        people.map((p) => [
          p.id,
          p.study_id,
          p.external_id,
          p.status,
          p.game_id,
          p.slot,
          p.completion_code,
        ]),
      );
      $("stats").textContent =
        `${stats.live_games} live games, ${stats.waiting} waiting, ${stats.ticks} ticks, ` +
        `p99 tick lateness ${stats.late_ms_p99.toFixed(1)} ms, ${stats.missed_ticks} missed` +
        (stats.storage_ok ? "" : " — STORAGE PROBLEM");
      document.body.dataset.state = "loaded";
      banner("");
    } catch (e) {
      banner(`Could not load (${e.message}). Check the admin token.`);
    }
  }

  // The live view: poll the watched game once a tick and draw it with its graph.
  let watched = null;
  let tickMs = 1000 / 15;

  async function watch(id) {
    watched = id;
    $("live").hidden = false;
    const ctx = $("live-canvas").getContext("2d");
    while (watched === id) {
      const t0 = performance.now();
      let g;
      try {
        g = await api.liveGame(id);
        if (g === null) {
          $("live-info").textContent = `Game ${id} has ended.`;
          watched = null;
          break;
        }
      } catch (e) {
        $("live-info").textContent = `Could not load game ${id} (${e.message}).`;
        watched = null;
        break;
      }
      const target = g.robot_target;
      LFGDraw.draw(ctx, {
        canvas: g.canvas,
        capture_radius: g.capture_radius,
        goals: g.goals,
        alive: g.alive,
        pos: g.pos,
        kinds: g.kinds,
        edges: g.graph.edges,
        leader: target === null || target < 0 ? null : target,
        leaderLabel: "robot's target",
        pulse: 0.5,
      });
      $("live-canvas").dataset.edges = String(g.graph.edges.length);
      $("live-canvas").dataset.arrows = g.graph.edges.length > 0 ? "shown" : "none";
      $("live-canvas").dataset.t = String(g.t);
      $("live-info").textContent =
        `Game ${g.id} (study ${g.study}), ${g.phase}, step ${g.t} / ${g.max_steps}` +
        (g.robot ? `; robot ${g.robot}, ${g.task} task` : "") +
        `; graph from ${g.graph.model}, ${g.graph.steps} steps watched`;
      await new Promise((ok) => setTimeout(ok, Math.max(0, tickMs - (performance.now() - t0))));
    }
  }

  function watchButton(id) {
    const b = document.createElement("button");
    b.type = "button";
    b.addEventListener("click", () => {
      watch(id);
      b.textContent = "watching";
    });
    return b;
  }

  // The live list is polled every 2 s. Its rows are kept by game id and only their text
  // changes, so a watch button is never replaced under a click (a replaced button loses
  // the click that began on it).
  async function refreshLive() {
    const live = await api.live();
    const tbody = $("live-games");
    const rows = new Map([...tbody.children].map((tr) => [tr.dataset.game, tr]));
    const keep = new Set();
    live.forEach((g, at) => {
      const key = String(g.id);
      keep.add(key);
      let tr = rows.get(key);
      if (!tr) {
        tr = document.createElement("tr");
        tr.dataset.game = key;
        for (let i = 0; i < 6; i++) tr.appendChild(document.createElement("td"));
        const td = document.createElement("td");
        td.appendChild(watchButton(g.id));
        tr.appendChild(td);
      }
      const cells = [
        g.id,
        g.study,
        g.paused ? "paused" : g.phase,
        g.t,
        g.kinds.join(", "),
        g.robot ? `${g.robot} (${g.task})` : "none",
      ];
      cells.forEach((c, i) => {
        const text = c === null || c === undefined ? "" : String(c);
        if (tr.children[i].textContent !== text) tr.children[i].textContent = text;
      });
      const b = tr.children[6].firstChild;
      const label = watched === g.id ? "watching" : "watch";
      if (b.textContent !== label) b.textContent = label;
      // In the server's order; a row already in place is left where it is.
      if (tbody.children[at] !== tr) tbody.insertBefore(tr, tbody.children[at] || null);
    });
    for (const [key, tr] of rows) if (!keep.has(key)) tr.remove();
  }

  $("refresh").addEventListener("click", refresh);
  $("new-study").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const f = new FormData(ev.target);
    const body = {
      name: f.get("name"),
      people: Number(f.get("people")),
      sim_humans: Number(f.get("sim_humans")),
      sim_model: f.get("sim_model"),
      n_goals: Number(f.get("n_goals")),
      max_steps: Number(f.get("max_steps")),
    };
    const robot = String(f.get("robot") || "").trim();
    if (robot && robot !== "none") {
      body.robot = robot;
      body.robot_task = f.get("robot_task");
      body.model = f.get("model");
    }
    try {
      const j = await api.createStudy(body);
      banner(`Created study ${j.id}: participants join at ${location.origin}${j.join_path}`, "warn");
      await refresh();
    } catch (e) {
      banner(`Could not create the study (${e.message}).`);
    }
  });
  $("export").addEventListener("click", async () => {
    const q = new URLSearchParams();
    if ($("export-study").value) q.set("study", $("export-study").value);
    if ($("complete-only").checked) q.set("complete_only", "true");
    try {
      const blob = await api.exportParquet(q);
      const a = $("download");
      a.href = URL.createObjectURL(blob);
      a.download = `lfg-${$("export-study").value || "all"}.parquet`;
      a.hidden = false;
      a.textContent = `download (${(blob.size / 1024).toFixed(1)} KiB)`;
      a.click();
    } catch (e) {
      banner(`Export failed (${e.message}).`);
    }
  });
  if ($("token").value) refresh();
  // The list of live games keeps itself current (the rest reloads on "Load").
  setInterval(() => {
    if ($("token").value.trim()) refreshLive().catch(() => {});
  }, 2000);
})();
