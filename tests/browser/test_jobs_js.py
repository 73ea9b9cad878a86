"""``static/jobs.js`` in real headless Chromium against the real server: ``runJob`` resolves with the JSON of
the synchronous route and reports the job's progress, an aborted signal cancels the job on the server,
a bad body rejects with that route's 422, and the ``JobProgress`` bar appears only for a job that runs
over its delay, with a Cancel button that stops it."""

from __future__ import annotations

from tests.browser.conftest import run

#: A sweep of a minute or more (40,000 points of the conditioning ripple): long enough to cancel.
LONG_SWEEP = {"sweep": {"vary": {"process.pad_speed": [0.5 + 0.01 * i for i in range(200)],
                                 "process.pressure": [1e4 + 100.0 * j for j in range(200)]},
                        "outputs": ["roller_ripple"]}}


WAIT_STATUS = """
  const post = async (url, body) => (await fetch(url, {
    method: 'POST', body: JSON.stringify(body), headers: { 'Content-Type': 'application/json' } })).json();
  const status = async (id) => (await fetch(`/api/jobs/${id}`)).json();
  const waitFor = async (id, wanted) => {
    for (let i = 0; i < 600; i += 1) {
      const job = await status(id);
      if (wanted.includes(job.status)) return job;
      await new Promise((r) => setTimeout(r, 50));
    }
    throw new Error(`job ${id} did not reach ${wanted}`);
  };
"""


def test_poll_delays_back_off_to_their_cap_and_fractions_follow_the_counts(blank):
    out = run(blank, """
      const m = await import('/static/jobs.js');
      return { delays: m.pollDelays(12), custom: m.pollDelays(4, 10, 30, 2),
               fractions: [m.jobFraction({ status: 'queued', done: 0, total: 0 }),
                           m.jobFraction({ status: 'running', done: 3, total: 12 }),
                           m.jobFraction({ status: 'done', done: 1, total: 1 }),
                           m.jobFraction({ status: 'cancelled', done: 5, total: 10 })] };
    """)
    delays = out["delays"]
    assert delays[:4] == [100, 150, 225, 338]  # 100 ms, then 1.5 times longer each poll
    assert all(b >= a for a, b in zip(delays, delays[1:])) and max(delays) == delays[-1] == 2000
    assert out["custom"] == [10, 20, 30, 30]
    assert out["fractions"] == [None, 0.25, 1, 0.5]


def test_run_job_resolves_with_the_synchronous_result_and_reports_progress(blank):
    n = 1500
    body = {"sweep": {"vary": {"process.pad_speed": [0.5 + 2.5 * i / n for i in range(n)]},
                      "outputs": ["roller_ripple", "spindle_torque"]}}
    out = run(blank, WAIT_STATUS + """
      const { runJob } = await import('/static/jobs.js');
      const seen = [];
      const result = await runJob('sweep', arg, { onProgress: (job) => seen.push(job) });
      const sync = await post('/api/sweep', arg);
      // the finished job's result is deleted from the server once fetched
      let gone = 0;
      for (let i = 0; i < 100 && !gone; i += 1) {
        const r = await fetch(`/api/jobs/${seen[0].id}`);
        if (r.status === 404) gone = (await r.json()).detail[0].msg;
        else await new Promise((r) => setTimeout(r, 50));
      }
      return { same: JSON.stringify(result) === JSON.stringify(sync),
               points: result.columns.roller_ripple.length,
               seen: seen.map((j) => [j.status, j.done, j.total, j.fraction]), gone };
    """, body)
    assert out["same"] and out["points"] == n
    seen = out["seen"]
    assert seen[0][0] in ("queued", "running") and seen[-1][0] == "done" and seen[-1][3] == 1
    fractions = [f for _, _, _, f in seen if f is not None]
    assert fractions == sorted(fractions)  # never backwards
    assert seen[-1][1] == seen[-1][2] > 1
    assert "deleted" in out["gone"]


def test_aborting_the_signal_cancels_the_job_on_the_server(blank):
    out = run(blank, WAIT_STATUS + """
      const { runJob } = await import('/static/jobs.js');
      const controller = new AbortController();
      let id = null;
      const onProgress = (job) => {
        id = job.id;
        if (job.status === 'running' && job.done > 0) controller.abort();
      };
      let error = null;
      try { await runJob('sweep', arg, { onProgress, signal: controller.signal }); }
      catch (err) { error = err.name; }
      const job = await waitFor(id, ['cancelled', 'done', 'failed']);
      return { error, status: job.status, done: job.done, total: job.total, requested: job.cancel_requested };
    """, LONG_SWEEP)
    assert out["error"] == "AbortError"
    assert out["status"] == "cancelled" and out["requested"] and out["done"] < out["total"]


def test_a_bad_body_rejects_with_the_422_of_the_synchronous_route(blank):
    body = {"sweep": {"vary": {"process.pressure": [1e4, 3e5]}}}
    out = run(blank, WAIT_STATUS + """
      const { runJob } = await import('/static/jobs.js');
      const sync = await post('/api/sweep', arg);
      try { await runJob('sweep', arg); return null; }
      catch (err) { return { name: err.name, status: err.status, same: JSON.stringify(err.detail) ===
                                                                            JSON.stringify(sync.detail),
                             message: err.message }; }
    """, body)
    assert out["status"] == 422 and out["same"] and "sweep.vary.process.pressure[1]" in out["message"]
    blank.problems.failed.clear()  # the 422s were asked for


def test_the_progress_bar_shows_only_past_its_delay_and_its_cancel_button_stops_the_job(blank):
    out = run(blank, WAIT_STATUS + """
      const { JobProgress } = await import('/static/jobs.js');
      const quick = new JobProgress({ label: 'Sweeping', delay: 1000 });
      document.body.append(quick.element);
      let shown = false;
      new MutationObserver(() => { if (!quick.element.hidden) shown = true; })
        .observe(quick.element, { attributes: true });
      const small = await quick.run('sweep', { sweep: { vary: { 'process.pressure': [1e4, 2e4] } } });
      const quickShown = shown, quickHidden = quick.element.hidden;

      const slow = new JobProgress({ label: 'Sweeping', delay: 300 });
      document.body.append(slow.element);
      const running = slow.run('sweep', arg).then(() => 'resolved', (err) => err.name);
      while (slow.element.hidden || slow.bar.value === 0 || !slow.bar.hasAttribute('value')) {
        await new Promise((r) => setTimeout(r, 50));
      }
      const during = { label: slow.text.textContent, value: slow.bar.value,
                       button: slow.element.querySelector('button').textContent };
      const jobs = (await (await fetch('/api/jobs')).json()).jobs;
      const id = jobs.find((j) => j.status === 'running' && j.kind === 'sweep').id;
      slow.element.querySelector('button').click();
      const outcome = await running;
      const job = await waitFor(id, ['cancelled', 'done', 'failed']);
      return { points: small.columns['process.pressure'].length, quickShown, quickHidden, during, outcome,
               hiddenAfter: slow.element.hidden, status: job.status };
    """, LONG_SWEEP)
    assert out["points"] == 2 and not out["quickShown"] and out["quickHidden"]
    during = out["during"]
    assert during["button"] == "Cancel" and 0 < during["value"] < 1
    assert during["label"].startswith("Sweeping: ") and during["label"].endswith(" %")
    assert out["outcome"] == "AbortError" and out["hiddenAfter"] and out["status"] == "cancelled"
