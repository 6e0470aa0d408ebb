// One job: live header (state, progress, ETA), live charts from the event stream, the stability report
// and plan, and cancel / download / delete buttons.
import { api, jobUrl } from './api.js';
import { LiveChart } from './charts.js';
import { downloadResult } from './download.js';
import { eta, h, num, percent, progressBar, setProgress, stageName, when } from './format.js';
import { details } from './details.js';
import { FINAL, followJob } from './stream.js';
import { recordsOf } from './series.js';
import { StageTable } from './stages.js';

const magnitude = (f) => (Array.isArray(f) ? Math.hypot(...f.map(Number)) : Math.abs(Number(f)));

// Per-grain force magnitudes of a record ([[fx,fy,fz],…]), or its mean force when that is all it has.
function forcesOf(rec) {
  if (Array.isArray(rec.force) && rec.force.length) return Array.isArray(rec.force[0]) ? rec.force.map(magnitude) : [magnitude(rec.force)];
  for (const k of ['force_mean', 'F_total', 'force_total']) if (rec[k] != null) return [magnitude(rec[k])];
  return null;
}

export function jobView(root, id) {
  const title = h('h1', {}, id);
  const state = h('span.state');
  const bar = progressBar(0, '');
  const pct = h('span.pct');
  const facts = h('dl.facts');
  const errorBox = h('p.error', { hidden: true });
  const live = h('small.live', {}, 'connecting…');
  const buttons = h('div.actions');
  const latest = h('dl.latest');
  const chartsBox = h('div.charts');
  const stages = new StageTable();
  const info = h('div.info');

  root.replaceChildren(h('section.job', {},
    h('p.back', {}, h('a', { href: '#/jobs' }, '← all jobs')),
    h('div.jobhead', {}, title, state, live),
    h('div.progressline', {}, bar, pct),
    facts, errorBox, buttons,
    h('h2', {}, 'Live'), latest, chartsBox,
    stages.box, info));

  const charts = {
    saturation: new LiveChart(chartsBox, { title: 'Saturation S_r', series: ['S_r'] }),
    suction: new LiveChart(chartsBox, { title: 'Suction s', unit: 'Pa', series: ['s'] }),
    force: null, // made on the first record, when the number of grains is known
    residual: new LiveChart(chartsBox, { title: 'Residual', series: ['residual'], log: true }),
  };
  chartsBox.dataset.points = '0';
  let job = null;
  let stream = null;
  let timer = null;
  let stopped = false;
  let points = 0;

  function addRecord(rec) {
    const x = Number(rec.step ?? rec.seq ?? points);
    charts.saturation.push(x, [rec.saturation]);
    charts.suction.push(x, [rec.suction]);
    charts.residual.push(x, [rec.residual]);
    const forces = forcesOf(rec);
    if (forces) {
      if (!charts.force) {
        const perGrain = forces.length > 1 && forces.length <= 6;
        const labels = perGrain ? forces.map((_, i) => `grain ${i}`) : [forces.length > 1 ? 'mean |F|' : '|F|'];
        charts.force = new LiveChart(chartsBox, { title: perGrain ? 'Capillary force per grain' : 'Mean capillary force', unit: 'N', series: labels });
        chartsBox.insertBefore(charts.force.box, charts.residual.box);
        charts.force.perGrain = perGrain;
      }
      const mean = forces.reduce((a, b) => a + b, 0) / forces.length;
      charts.force.push(x, charts.force.perGrain ? forces : [mean]);
    }
    points++;
    chartsBox.dataset.points = String(points);
    showLatest(rec);
  }

  function showLatest(rec) {
    const rows = [['step', rec.step], ['time [s]', rec.time], ['stage', stageName(rec.stage)],
      ['V_w [m³]', rec.volume_liquid], ['S_r', rec.saturation], ['θ_w', rec.water_content],
      ['s [Pa]', rec.suction], ['p_cap [Pa]', rec.p_cap], ['χ', rec.chi], ['residual', rec.residual]];
    latest.replaceChildren(...rows.filter(([, v]) => v != null).map(([k, v]) => h('div', {}, h('dt', {}, k), h('dd', {}, typeof v === 'number' ? num(v) : v))));
  }

  function showJob(j) {
    job = { ...(job || {}), ...j };
    title.textContent = job.name || job.spec?.name || job.id;
    state.className = `state s-${job.state}`;
    state.textContent = job.state;
    setProgress(bar, job.progress, job.state);
    pct.textContent = percent(job.progress);
    const device = typeof job.device === 'object' && job.device ? job.device.name || job.device.id : job.device;
    const stage = stageName(job.stage) + (job.n_stages > 0 && job.stage_index >= 0 ? ` (${job.stage_index + 1} of ${job.n_stages})` : '');
    const rows = [['id', job.id], ['owner', job.owner], ['stage', stage], ['step', job.step],
      ['ETA', FINAL.has(job.state) ? null : eta(job.eta_s)], ['MLUPS', job.mlups != null ? num(job.mlups, 3) : null],
      ['device', device], ['created', when(job.created_at)], ['finished', when(job.finished_at)]];
    facts.replaceChildren(...rows.filter(([, v]) => v != null && v !== '').map(([k, v]) => h('div', {}, h('dt', {}, k), h('dd', {}, String(v)))));
    const err = job.error;
    errorBox.hidden = !err;
    if (err) errorBox.textContent = typeof err === 'string' ? err : err.message || err.detail || JSON.stringify(err);
    renderButtons();
  }

  // Rebuilt only when the job's state changes: records arrive many times a second, and a button replaced
  // under the pointer between mousedown and mouseup loses the click.
  let buttonsState = null;
  function renderButtons() {
    if (job.state === buttonsState) return;
    buttonsState = job.state;
    const list = [];
    if (job.state === 'queued' || job.state === 'running') {
      list.push(h('button.danger', { type: 'button', id: 'cancel', onclick: cancel }, 'Cancel'));
    }
    if (job.state === 'succeeded' || job.state === 'cancelled' || job.state === 'failed' || job.state === 'running') {
      list.push(h('button', { type: 'button', id: 'download', onclick: (e) => downloadResult(job.id, e.currentTarget) },
        job.state === 'succeeded' ? 'Download result (HDF5)' : 'Download partial result'));
    }
    if (FINAL.has(job.state)) list.push(h('button.secondary', { type: 'button', id: 'delete', onclick: remove }, 'Delete'));
    buttons.replaceChildren(...list);
  }

  async function cancel(e) {
    e.currentTarget.disabled = true;
    try { showJob(await api(`${jobUrl(id)}/cancel`, { method: 'POST' })); } catch (err) {
      buttonsState = null; // rebuilt enabled by the refresh below
      alert(`Cancel failed: ${err.message}`);
    }
    refresh();
  }

  async function remove() {
    if (!confirm(`Delete job ${id} and its files?`)) return;
    try { await api(jobUrl(id), { method: 'DELETE' }); location.hash = '#/jobs'; } catch (err) { alert(`Delete failed: ${err.message}`); }
  }

  async function refresh() {
    clearTimeout(timer);
    try {
      const j = await api(jobUrl(id));
      if (stopped) return;
      showJob(j);
      if (Array.isArray(j.stages)) j.stages.forEach((st) => stages.add(st));
      info.replaceChildren(...details(j));
    } catch (err) {
      if (err.status === 404) { root.replaceChildren(h('p.error', {}, `No job ${id} (or it is not yours).`)); stopped = true; return; }
      live.textContent = `status: ${err.message}`;
    }
    if (!stopped && !FINAL.has(job?.state)) timer = setTimeout(refresh, 3000);
  }

  function onEvent(ev) {
    const d = ev.data && typeof ev.data === 'object' ? ev.data : {};
    if (ev.event === 'record') {
      addRecord(d);
      showJob({ step: d.step ?? job?.step, stage: d.stage ?? job?.stage, ...(d.progress != null ? { progress: d.progress } : {}) });
    } else if (ev.event === 'progress') {
      showJob(d);
    } else if (ev.event === 'stage') {
      stages.add(d);
    } else if (ev.event === 'state') {
      showJob(d);
      if (FINAL.has(d.state)) refresh();
    }
  }

  async function start() {
    await refresh();
    if (stopped) return;
    let last = null;
    try { // history first (thinned by the server), then the live stream from the last seq on
      const body = await api(`${jobUrl(id)}/series?format=json&max_points=1000`);
      const recs = recordsOf(body);
      recs.forEach(addRecord);
      if (recs.length && recs[recs.length - 1].seq != null) last = recs[recs.length - 1].seq;
    } catch { /* no series yet: the stream sends everything */ }
    if (stopped) return;
    stream = followJob(id, {
      lastEventId: last,
      onEvent,
      onStatus: (s, detail) => { live.textContent = s === 'live' ? '● live' : s === 'ended' ? 'stream ended' : detail || s; live.dataset.status = s; },
    });
  }
  start();

  return () => {
    stopped = true;
    clearTimeout(timer);
    if (stream) stream.stop();
    Object.values(charts).forEach((c) => c && c.destroy());
  };
}
