"""Unit tests of the browser UI's pure modules, run in real headless Chromium.

Each test opens a small same-origin document, imports the module from ``/static/`` with a
dynamic ``import()`` inside the page and checks what it computes: the store and its URL round
trip (state.js), unit conversion (units.js), number formatting (format.js), the API requests
built from a state (sources.js), the option specs read from the server's JSON Schema
(schema.js) and preset matching (presets.js). The inputs are the specs the server serves, so the
modules are checked against the real registry.
"""

from __future__ import annotations

import json
import urllib.request

import pytest
from cmp_explorer.api.routes.monitor import SynthesisOptions
from cmp_explorer.schemas import SimulationOptions

from cmpmodel import PARAMETERS, units
from tests.browser.conftest import run

FT_MIN = 0.3048 / 60


SETUP = """
  const get = (u) => fetch(u).then((r) => r.json());
  const { State } = await import('/static/state.js');
  const registry = await get('/api/parameters');
  const simSchema = await get('/api/simulate/options');
  const simDefaults = { friction: simSchema.properties.friction.default,
                        duration: simSchema.properties.duration.default };
  const fresh = () => new State(registry, simDefaults);
"""


def test_state_url_round_trip_restores_every_kind_of_value(blank):
    out = run(blank, SETUP + """
      const a = fresh();
      a.set('process.pad_speed', 1.2345678901234);
      a.set('friction.mu_c', 0.3);
      a.set('conditioner.cycles', 7);
      a.set('conditioner.half_range', 0.2);
      a.set('tool.kind', 'rotary');
      a.setSim('duration', 90);
      a.setSim('friction', 'dynamic');
      a.setUnits('si');
      const query = a.toQuery();
      const b = fresh();
      b.fromQuery('?' + query);
      const d = fresh();
      const c = fresh();
      c.fromQuery('?conditioner.half_range=0.2');
      const auto = c.get('conditioner.half_range');
      c.fromQuery('?conditioner.half_range=auto&process.pressure=auto');
      return { auto, nullable: c.get('conditioner.half_range'), notNullable: c.get('process.pressure'),
               query, original: a.params, params: b.params, sim: b.sim, units: b.units,
               defaultsQuery: d.toQuery() };
    """)
    for g, values in out["original"].items():  # numbers travel with 12 significant digits
        for k, v in values.items():
            restored = out["params"][g][k]
            assert restored == (pytest.approx(v, rel=1e-11) if isinstance(v, float) else v), f"{g}.{k}"
    assert out["params"]["process"]["pad_speed"] != 1.2345678901234
    assert out["params"]["conditioner"]["half_range"] == 0.2
    assert out["auto"] == 0.2 and out["nullable"] is None  # "auto" stands for null where it is allowed
    assert out["notNullable"] == "auto"  # elsewhere it goes to the server, which names the field
    assert out["params"]["conditioner"]["cycles"] == 7 and out["params"]["tool"]["kind"] == "rotary"
    assert out["sim"] == {"friction": "dynamic", "duration": 90} and out["units"] == "si"
    assert "conditioner.half_range=0.2" in out["query"] and "units=si" in out["query"]
    assert out["defaultsQuery"] == ""  # only what differs from the defaults goes into the URL


def test_state_url_ignores_unknown_keys_and_keeps_bad_numbers_for_the_server(blank):
    out = run(blank, SETUP + """
      const s = fresh();
      s.fromQuery('?nonsense=1&process.pressure=abc&units=imperial&sim.unknown=3&wafer.radius=0.1');
      return { params: s.params, units: s.units, sim: s.sim };
    """)
    assert out["params"]["process"]["pressure"] == "abc"  # the server names the field
    assert out["params"]["wafer"]["radius"] == 0.1
    assert out["units"] == "eng" and set(out["sim"]) == {"friction", "duration"}


def test_store_notifies_its_subscribers_and_cannot_be_changed_behind_their_back(blank):
    out = run(blank, SETUP + """
      const s = fresh();
      const seen = [];
      const off = s.subscribe((c) => seen.push(c));
      const changed = s.set('process.pressure', 30000, { origin: 'slider' });
      const same = s.set('process.pressure', 30000);
      s.setSim('duration', 120);
      s.setSim('nothing', 1);
      s.setUnits('si');
      s.setUnits('imperial');
      const snap = s.snapshot();
      s.replace({ process: { pad_speed: 2 } }, { origin: 'preset' });
      const afterReplace = { pressure: s.get('process.pressure'), pad: s.get('process.pad_speed'),
                             duration: s.sim.duration };
      s.restore(snap);
      const restored = { pressure: s.get('process.pressure'), duration: s.sim.duration };
      off();
      s.set('process.pressure', 1000);
      const errors = [];
      for (const f of [() => { s.sim = {}; }, () => { s.params = {}; }, () => { s.units = 'si'; },
                       () => { s.params.process.pressure = 1; }, () => { s.sim.duration = 1; }]) {
        try { f(); errors.push(null); } catch (e) { errors.push(e.name); }
      }
      return { seen, changed, same, afterReplace, restored, errors, pressure: s.get('process.pressure'),
               snapPressure: snap.params.process.pressure };
    """)
    kinds = [(c["kind"], c["paths"][:1], c["origin"]) for c in out["seen"]]
    assert kinds[:3] == [("param", ["process.pressure"], "slider"), ("sim", ["sim.duration"], ""),
                         ("units", [], "")]
    assert kinds[3][0] == "replace" and kinds[3][2] == "preset" and kinds[4][0] == "replace"
    assert len(kinds) == 5  # unchanged values, unknown keys and unknown systems tell nobody
    assert out["changed"] is True and out["same"] is False
    defaults = {s.path: s.default for s in PARAMETERS}
    assert out["afterReplace"] == {"pressure": defaults["process.pressure"], "pad": 2, "duration": 120}
    assert out["restored"] == {"pressure": 30000, "duration": 120}
    assert out["errors"] == ["TypeError"] * 5
    assert out["pressure"] == 1000 and out["snapPressure"] == 30000  # a snapshot stays as it was


def test_units_convert_with_the_server_table(blank):
    out = run(blank, """
      const { UnitTable, unitLabel } = await import('/static/units.js');
      const t = new UnitTable(await fetch('/api/units').then((r) => r.json()));
      let unknown = null;
      try { t.factor('furlong/fortnight'); } catch (e) { unknown = e.message; }
      return { ftmin: t.toDisplay(1.016, 'ft/min'), back: t.toSI(200, 'ft/min'),
               arr: t.toDisplay([0.1, null, 0.2], 'mm'), nul: t.toDisplay(null, 'mm'),
               psi: t.toSI(3, 'psi'), unknown, one: unitLabel('1'), pa: unitLabel('Pa') };
    """)
    assert out["ftmin"] == pytest.approx(200.0, rel=1e-9)
    assert out["back"] == pytest.approx(200 * FT_MIN, rel=1e-12)
    assert out["arr"] == [pytest.approx(100.0), None, pytest.approx(200.0)] and out["nul"] is None
    assert out["psi"] == pytest.approx(units.to_si(3.0, "psi"), rel=1e-12)
    assert "furlong" in out["unknown"] and out["one"] == "" and out["pa"] == "Pa"


def test_number_formatter(blank):
    out = run(blank, """
      const { fmt, percent, esc } = await import('/static/format.js');
      return [fmt(0), fmt(1234.5678), fmt(6.15049, 3), fmt(-0.000123456), fmt(1.5e-5, 3), fmt(2.5e6),
              fmt(null), fmt(NaN), fmt(Infinity), fmt(0.1 + 0.2, 4), percent(0.012345), percent(null),
              esc('<a href="x">&</a>')];
    """)
    assert out == ["0", "1235", "6.15", "-0.0001235", "1.5e-5", "2.5e+6", "–", "–", "–", "0.3",
                   "1.23 %", "–", "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"]


def test_requests_built_from_the_state_are_what_the_server_accepts(blank, server_url):
    out = run(blank, SETUP + """
      const src = await import('/static/sources.js');
      const { PLOTS } = await import('/static/plots.js');
      const s = fresh();
      s.setSim('duration', 90);
      const all = src.requestsFor(PLOTS, s);
      const one = src.requestsFor(PLOTS.filter((p) => p.id === 'torque-time'), s).map((r) => r.source);
      const mapKey = src.sourceKey('map', s);
      const torquesKey = src.sourceKey('torques', s);
      s.set('process.pad_speed', 2.0);
      const keys = { map: src.sourceKey('map', s) === mapKey,
                     torques: src.sourceKey('torques', s) === torquesKey };
      const linear = src.skipReason('simulate', s);
      s.set('tool.kind', 'rotary');
      const csv = src.csvRequest('coverage', s);
      const long = src.requestBody('simulate', { params: s.params, sim: { ...s.sim, duration: 3000 } });
      return { all, one, keys, linear, rotary: src.skipReason('simulate', s), csv: csv.url,
               longDt: long.simulation.dt };
    """)
    by_source = {r["source"]: r for r in out["all"]}
    assert out["all"][0]["source"] == "torques"  # the headline's source first
    assert set(by_source) == {"torques", "map", "friction", "kinematics", "simulate", "conditioning",
                              "coverage", "pattern"}
    assert out["one"] == ["torques", "simulate"]
    sim = by_source["simulate"]["body"]["simulation"]
    assert sim["duration"] == 90 and sim["dt"] == pytest.approx(0.3)  # about 300 samples
    assert out["longDt"] == pytest.approx(10.0)
    assert sim["dt"] == pytest.approx(max(0.05, 90 / 300))
    assert by_source["map"]["body"] == {"wafer": {"radius": 0.15}}
    assert out["keys"] == {"map": True, "torques": False}  # the E map does not depend on the pad speed
    assert out["linear"] is None and "linear belt" in out["rotary"]
    assert out["csv"] == "/api/conditioning?format=csv&part=coverage"
    for r in out["all"]:
        req = urllib.request.Request(server_url + r["url"], data=json.dumps(r["body"]).encode(),
                                     headers={"Content-Type": "application/json"}, method="POST")
        with urllib.request.urlopen(req, timeout=60) as resp:
            assert resp.status == 200, r["source"]


def test_option_specs_come_from_the_server_schema(blank):
    out = run(blank, """
      const { field, accepts } = await import('/static/schema.js');
      const get = (u) => fetch(u).then((r) => r.json());
      const mon = (await get('/api/monitor/options')).synthesis;
      const sim = await get('/api/simulate/options');
      const dt = field(mon, [], 'dt');
      const noise = field(mon, ['sensor'], 'noise_std');
      const delta = field(mon, ['events', 'kind=friction_step'], 'delta_mu_c');
      const mode = field(mon, ['events', 'kind=conditioner_fault'], 'mode');
      const seed = field(mon, [], 'seed');
      const duration = field(sim, [], 'duration');
      let missing = null;
      try { field(mon, ['sensor'], 'nothing'); } catch (e) { missing = e.message; }
      return { dt, noise, delta, mode, seed, duration, missing,
               accepts: [accepts(dt, dt.max), accepts(dt, dt.max * 1.01), accepts(dt, 0), accepts(dt, 1e-6),
                         accepts(seed, 1.5), accepts(seed, 3), accepts(dt, NaN)] };
    """)
    syn = SynthesisOptions.model_json_schema()
    assert out["dt"]["max"] == syn["properties"]["dt"]["maximum"] and out["dt"]["exclusiveMin"]
    assert out["dt"]["default"] == SynthesisOptions().dt
    assert out["noise"]["default"] == SynthesisOptions().sensor.noise_std
    assert (out["delta"]["min"], out["delta"]["max"]) == (-2.0, 2.0)
    assert sorted(out["mode"]["choices"]) == ["lift_off", "stall"]
    assert out["seed"]["integer"] and out["seed"]["min"] == 0
    sim = SimulationOptions.model_json_schema()["properties"]["duration"]
    assert out["duration"]["max"] == sim["maximum"]
    assert out["duration"]["default"] == SimulationOptions().duration
    assert "nothing" in out["missing"]
    assert out["accepts"] == [True, False, False, True, False, True, False]


def test_presets_match_their_own_parameters_only(blank, server_url):
    out = run(blank, """
      const { matchingPreset, sameParams } = await import('/static/presets.js');
      const presets = (await fetch('/api/presets').then((r) => r.json())).presets;
      const own = presets.map((p) => matchingPreset(presets, p.full)?.name);
      const first = presets[0].full;
      const p0 = first.process.pressure;
      const scaled = (f) => ({ ...first, process: { ...first.process, pressure: p0 * f } });
      const nudged = scaled(1 + 1e-6), rounded = scaled(1 + 1e-12);
      return { own, nudged: sameParams(nudged, first), rounded: sameParams(rounded, first),
               none: matchingPreset(presets, nudged)?.name !== presets[0].name };
    """)
    with urllib.request.urlopen(server_url + "/api/presets", timeout=30) as r:
        presets = json.load(r)["presets"]
    # the menu names the first preset with the same parameters (two presets may coincide)
    assert out["own"] == [next(q["name"] for q in presets if q["full"] == p["full"]) for p in presets]
    assert len(set(out["own"])) > 1
    assert out["nudged"] is False and out["rounded"] is True and out["none"]


def test_snapshot_url_encoding_round_trip_and_differences(blank):
    out = run(blank, SETUP + """
      const { encodeSnapshot, decodeSnapshot, differingPaths, difference, overlayTraces } =
        await import('/static/compare.js');
      const s = fresh();
      s.set('process.pad_speed', 1.2345678901234);
      s.set('conditioner.half_range', 0.2);
      s.set('tool.kind', 'rotary');
      s.set('conditioner.enabled', false);
      s.setSim('duration', 90);
      const snap = { name: 'high p*1 é', ...s.snapshot() };
      const text = encodeSnapshot(snap, s);
      const back = decodeSnapshot(text, fresh());
      const q = new URLSearchParams(); q.append('snap', text);
      const defaults = encodeSnapshot({ name: 'A', ...fresh().snapshot() }, s);
      const auto = decodeSnapshot('B*conditioner.half_range*auto*nonsense*3*process.pressure', s);
      const traces = overlayTraces([
        { type: 'scatter', mode: 'lines', x: [1, 2], y: [3, 4], name: 'g', line: { width: 2 } },
        { type: 'scatter', mode: 'lines', x: [1, 2], y: [3, 3], name: 'tangent', line: { width: 1.3 } },
        { type: 'scatter', mode: 'lines', x: [null], y: [null], name: 'legend only' },
        { type: 'heatmap', x: [0, 1], y: [0, 1], z: [[1, 2], [3, 4]] }], 'A', '#123456');
      return { text, query: q.toString(), back, defaults, auto, original: s.params, sim: s.sim,
               differing: differingPaths(back, { params: s.defaults }, s).sort(),
               diffs: [difference(110, 100), difference(90, 100), difference(1 + 1e-15, 1),
                       difference(NaN, 1)],
               traces, empty: decodeSnapshot('*process.pressure*1', s) };
    """)
    assert out["defaults"] == "A"  # nothing but the name for the defaults
    assert out["text"].count("*") == 2 * 5  # name, then path and value of each difference
    assert out["text"].startswith("high p·1 é*") and "process.pad_speed*1.23456789012" in out["text"]
    assert out["query"].count("*") == out["text"].count("*")  # travels unescaped in a URL query
    back = out["back"]
    assert back["name"] == "high p·1 é"  # "*" is the separator: a name cannot hold it
    assert back["params"]["process"]["pad_speed"] == pytest.approx(1.2345678901234, rel=1e-11)
    assert back["params"]["conditioner"]["half_range"] == 0.2
    assert back["params"]["tool"]["kind"] == "rotary" and back["params"]["conditioner"]["enabled"] is False
    assert back["sim"]["duration"] == 90 and back["sim"]["friction"] == out["sim"]["friction"]
    for g, values in out["original"].items():
        for k, v in values.items():
            want = pytest.approx(v, rel=1e-11) if isinstance(v, float) else v
            assert back["params"][g][k] == want, f"{g}.{k}"
    assert out["differing"] == ["conditioner.enabled", "conditioner.half_range", "process.pad_speed",
                                "tool.kind"]
    # "auto" is null where allowed; unknown paths and a dangling path are ignored
    assert out["auto"]["params"]["conditioner"]["half_range"] is None
    assert out["auto"]["params"]["process"]["pressure"] == pytest.approx(3 * 6894.757293168361, rel=1e-9)
    assert out["empty"] is None  # a snapshot needs a name
    assert out["diffs"] == ["+10 (+10 %)", "-10 (-10 %)", "+0 (+0 %)", ""]
    names = [t["name"] for t in out["traces"]]
    assert names == ["A: g", "A"]  # main curve dashed in the snapshot colour, the map as contours
    assert out["traces"][0]["line"] == {"color": "#123456", "width": 1.6, "dash": "dash"}
    assert out["traces"][1]["type"] == "contour" and out["traces"][1]["contours"]["coloring"] == "none"


def test_sweep_grid_and_tornado_order(blank, server_url):
    out = run(blank, """
      const { gridValues, sweepable } = await import('/static/sweep.js');
      const { tornadoBars } = await import('/static/sensitivity.js');
      const registry = await fetch('/api/parameters').then((r) => r.json());
      const answer = await fetch('/api/sensitivity', {
        method: 'POST', headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify({ sensitivity: { method: 'local', outputs: ['roller_ripple'] } }),
      }).then((r) => r.json());
      return { lin: gridValues(1, 3, 5), log: gridValues(1, 100, 3, true), one: gridValues(2, 9, 1),
               linear: sweepable(registry, 'linear').map((s) => s.path),
               rotary: sweepable(registry, 'rotary').map((s) => s.path),
               tornado: tornadoBars(answer, 'roller_ripple', 5), answer };
    """)
    assert out["lin"] == [1, 1.5, 2, 2.5, 3] and out["one"] == [2]
    assert out["log"] == pytest.approx([1, 10, 100])
    specs = {s.path: s for s in PARAMETERS}
    for path in out["linear"]:
        assert specs[path].type in ("float", "int")
        assert not specs[path].tools or "linear" in specs[path].tools
    assert "tool.belt_length" in out["linear"] and "tool.belt_length" not in out["rotary"]
    assert "tool.platen_speed" in out["rotary"] and "conditioner.kind" not in out["linear"]
    bars = out["tornado"]["bars"]
    el = out["answer"]["elasticities"]["roller_ripple"]
    nonzero = [p for p, v in el.items() if v]
    assert len(bars) == 5 and out["tornado"]["rest"] == len(el) - 5
    largest = sorted((abs(el[p]) for p in nonzero), reverse=True)[:5]
    assert [abs(b["value"]) for b in bars] == pytest.approx(largest, rel=1e-4)
    # elasticities equal to what the differences resolve (θ, r, p, Δμ all ±1 for the ripple, -1.000001
    # for 1/θ) keep the path order
    ones = [b["path"] for b in bars[1:]]
    assert all(abs(abs(el[p]) - 1) < 1e-4 for p in ones) and ones == sorted(ones)
    assert bars[0]["path"] == "wafer.radius" and bars[0]["symbol"] == "R"
    assert "process.carrier_speed" not in [b["path"] for b in bars]  # elasticity 0: no bar
    assert all(b["reason"] == out["answer"]["reasons"]["roller_ripple"][b["path"]] for b in bars)


def test_held_ranges_hold_the_data_and_stay_over_small_steps(blank):
    out = run(blank, """
      const { heldRange } = await import('/static/plots.js');
      const { rangeUpdates } = await import('/static/redraw.js');
      const cases = [[0.85, 1.2375], [3.4, 4.25], [138.1, 261.8], [0, 0.00698], [-2.5e-7, 3e-7], [1, 1],
                     [0, 0], [-5, -5], [12.3456, 12.3457]];
      const fresh = cases.map(([lo, hi]) => [lo, hi, heldRange(lo, hi)]);
      let misses = 0; // round decimal ends, as unit conversions make them
      for (let i = 0; i < 20000; i++) {
        const lo = Math.round(Math.random() * 1e4) / 100, hi = lo + Math.round(Math.random() * 1e4) / 1000;
        const [a, b] = heldRange(lo, hi);
        if (!(a <= lo && hi <= b && b > a)) misses++;
      }
      // an axis plotly draws reversed: a new range keeps it reversed
      const reversed = rangeUpdates({ yaxis: { type: 'linear', range: [10, 0] } },
                                    { yaxis: { autorange: 'reversed' } }, [{ y: [20, 30] }], {});
      return { fresh, misses, reversed,
               kept: heldRange(150, 250, [120, 280]), left: heldRange(100, 250, [120, 280]),
               shrunk: heldRange(200, 240, [120, 280]),
               // data growing step by step (a drag): how often the range moves over 40 steps of 1 %
               moves: (() => {
                 let r = heldRange(100, 200), n = 0;
                 for (let k = 1; k <= 40; k++) {
                   const hi = 200 * 1.01 ** k, next = heldRange(100, hi, r);
                   if (next !== r) n++;
                   if (!(next[0] <= 100 && hi <= next[1])) n += 100;
                   r = next;
                 }
                 return n; })() };
    """)
    for lo, hi, (a, b) in out["fresh"]:
        assert a <= lo and hi <= b and b > a, (lo, hi, a, b)
        span = (hi - lo) or abs(hi) * 0.1 or 1  # a point: a tenth of its value, or 1
        assert b - a <= 2 * span  # not much wider than the data
    assert out["fresh"][2][2] == pytest.approx([120, 280])  # ends on a round step of about span/8
    assert out["misses"] == 0
    assert out["kept"] == [120, 280]  # the drawn range holds the data and they span half of it
    lo, hi = out["left"]
    assert lo <= 100 and hi >= 250 and [lo, hi] != [120, 280]
    assert lo >= 100 - 0.25 * 150 - 25 and hi == 250  # room on the side the data left by, none on the other
    assert 1 <= out["moves"] <= 3  # held for several steps after each move (5 moves without the room)
    lo, hi = out["shrunk"]
    assert 200 >= lo > 120 and 240 <= hi < 280
    lo, hi = out["reversed"]["yaxis"]["range"]
    assert lo > hi and hi <= 20 and lo >= 30


def test_colour_bar_ticks_are_round_steps_inside_the_range_labelled_with_the_decimals_they_need(blank):
    out = run(blank, """
      const { colourTicks } = await import('/static/plots.js');
      const cases = [[120, 280], [0, 1.25], [0.35, 0.4125], [-3, 7.5], [0, 0.00698], [987.5, 1012.5], [1, 1]];
      const given = cases.map(([lo, hi]) => [lo, hi, colourTicks(lo, hi)]);
      let bad = 0;
      for (let i = 0; i < 5000; i++) {
        const lo = (Math.random() - 0.3) * 10 ** (4 * Math.random() - 2);
        const hi = lo + 10 ** (4 * Math.random() - 2);
        const t = colourTicks(lo, hi);
        const ok = t.tickvals.length >= 2 && t.tickvals.length <= 11
          && t.tickvals.every((v, k) => v >= lo && v <= hi && (k === 0 || v > t.tickvals[k - 1]))
          && t.ticktext.every((s, k) => Math.abs(Number(s.replace('\\u2212', '-')) - t.tickvals[k])
                                        <= 1e-9 * Math.abs(hi));
        if (!ok) bad++;
      }
      return { given, bad };
    """)
    assert out["bad"] == 0
    by_range = {(lo, hi): t for lo, hi, t in out["given"]}
    assert by_range[(120, 280)]["ticktext"] == ["150", "200", "250"]  # steps of 50 over 160
    assert by_range[(0, 1.25)]["ticktext"] == ["0", "0.5", "1"]  # trailing zeros dropped, as plotly does
    assert by_range[(0.35, 0.4125)]["ticktext"] == ["0.36", "0.38", "0.4"]
    assert by_range[(-3, 7.5)]["ticktext"] == ["\u22122", "0", "2", "4", "6"]  # plotly's minus sign
    assert by_range[(0, 0.00698)]["ticktext"] == ["0", "0.002", "0.004", "0.006"]
    assert by_range[(987.5, 1012.5)]["tickvals"] == [990, 995, 1000, 1005, 1010]
    assert by_range[(120, 280)]["tickvals"] == [150, 200, 250]
    assert by_range[(1, 1)] == {}  # no span: plotly's own ticks
    for _, _, t in out["given"][:-1]:
        assert t["tickmode"] == "array" and len(t["tickvals"]) == len(t["ticktext"])
