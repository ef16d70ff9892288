// End-to-end test of the A/B test page in headless Chromium (Debian's /usr/bin/chromium):
// plan a small study with the real CLI (natural motion, the template system and a submitted
// system read from files), render preview videos, open the page from file://
// for each participant, play and answer every trial, export the CSV, and check that
// `headwarp analyze` on the export gives exactly the answers that were clicked.
//
//   node page_test.mjs --cli BUILD/cli/headwarp [--work DIR] [--chromium /usr/bin/chromium]
import {execFileSync} from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import {pathToFileURL} from 'node:url';
import {chromium} from 'playwright-core';

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
const cli = opt('--cli');
const browserPath = opt('--chromium', '/usr/bin/chromium');
const work = opt('--work', fs.mkdtempSync(path.join(os.tmpdir(), 'headwarp-page-')));
if (!cli) throw new Error('usage: node page_test.mjs --cli PATH/TO/headwarp');

let failures = 0;
let passes = 0;
function check(cond, what) {
  if (cond) { passes++; } else { failures++; console.error('FAILED: ' + what); }
}
function run(cmd, argv) {
  return execFileSync(cmd, argv, {cwd: work, encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe']});
}
function parseCsv(text) {
  const lines = text.trim().split('\n');
  const header = lines[0].split(',');
  return lines.slice(1).map((l) => Object.fromEntries(l.split(',').map((v, i) => [header[i], v])));
}

// A BVH of `seconds` at 30 fps whose "Head" joint turns at `rate` degrees per second.
function tinyBvh(seconds, rate) {
  const frames = Math.round(seconds * 30);
  let text = 'HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n' +
    ' CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
    ' JOINT Head\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n' +
    '  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\nMOTION\n' +
    `Frames: ${frames}\nFrame Time: ${1 / 30}\n`;
  for (let i = 0; i < frames; i++) text += `0 0 0 0 0 0 0 ${-0.5 * rate * i / 30} ${rate * i / 30}\n`;
  return text;
}

// 1. A small paper-design study: 4 comparisons (2 + 1 + 1) and one attention check each.
fs.mkdirSync(work, {recursive: true});
const stories = [];
for (let i = 0; i < 4; i++) {
  run('ffmpeg', ['-nostdin', '-loglevel', 'error', '-y', '-f', 'lavfi', '-i',
    `sine=frequency=${220 + 110 * i}:sample_rate=16000:duration=2`, `story${i}.wav`]);
  fs.writeFileSync(path.join(work, `story${i}.bvh`), tinyBvh(2, 6));
  fs.writeFileSync(path.join(work, `story${i}_mysys.bvh`), tinyBvh(2, 12));
  stories.push({id: `story${i}`, audio: `story${i}.wav`, mocap: `story${i}.bvh`, duration_s: 2,
    motion: {mysys: `story${i}_mysys.bvh`}});
}
const study = {
  name: 'pagetest', seed: 7, design: 'paper', participants: 2, comparisons_per_participant: 4,
  segment_duration_s: 1, attention_checks: 1, allow_equal: true,
  systems: [{id: 'natural', source: 'mocap', label: 'Motion capture'},
    {id: 'template', label: 'Template'}, {id: 'mysys', source: 'files', label: 'Submitted'}],
  stories,
};
fs.writeFileSync(path.join(work, 'study.json'), JSON.stringify(study, null, 1));
run(cli, ['stimuli', 'plan', 'study.json', '-o', 'plan']);
run(cli, ['stimuli', 'render', 'plan', '--preview', '--jobs', '2']);
const key = JSON.parse(fs.readFileSync(path.join(work, 'plan', 'key.json'), 'utf8'));
const byTrial = Object.fromEntries(key.trials.map((t) => [t.trial_id, t]));

// 2. The browser, with the closed-network flags this machine needs.
const browser = await chromium.launch({
  executablePath: browserPath,
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--autoplay-policy=no-user-gesture-required', '--allow-file-access-from-files'],
});
const context = await browser.newContext({acceptDownloads: true});
const page = await context.newPage();
page.on('pageerror', (e) => { failures++; console.error('page error: ' + e.message); });
const pageUrl = pathToFileURL(path.join(work, 'plan', 'page', 'index.html')).href;
const answerCycle = ['left', 'right', 'equal'];
const clicked = {};

async function answerAll(participant, {reloadAfter = -1} = {}) {
  clicked[participant] = [];
  let n = 0;
  for (;;) {
    await page.waitForSelector('#trial:not([hidden]), #done:not([hidden])');
    if (await page.isVisible('#done')) break;
    const progress = await page.textContent('#progress');
    const position = Number(/Comparison (\d+) of/.exec(progress)[1]) - 1;
    const trialId = await page.evaluate(([p, i]) =>
      window.HEADWARP_STUDY.participants[p][i].trial_id, [participant, position]);
    const t = byTrial[trialId];
    check(t && t.participant === participant, `${participant}: trial ${trialId} is theirs`);
    check(await page.isDisabled('#answer-left'), 'answers disabled before the videos were watched');
    await page.click('#play-button');
    await page.waitForTimeout(250);
    const drift = await page.evaluate(() => Math.abs(
      document.getElementById('video-left').currentTime -
      document.getElementById('video-right').currentTime));
    check(drift < 0.15, `synchronised start (drift ${drift.toFixed(3)} s)`);
    await page.waitForSelector('#answer-left:enabled', {timeout: 30000});
    // Attention checks are answered as instructed; the rest cycle left, right, equal.
    const answer = t.attention_check ? t.expected_answer : answerCycle[n % 3];
    await page.click(`#answer-${answer}`);
    clicked[participant].push({trial_id: trialId, answer, position});
    n++;
    if (n === reloadAfter) {
      // Answers survive a reload (localStorage) and the page resumes at the next trial.
      // (P02 came in through the form, so the reloaded page asks for the ID again.)
      await page.reload();
      await page.waitForSelector('#start:not([hidden])');
      await page.fill('#participant-input', participant);
      await page.click('#start-button');
      await page.waitForSelector('#trial:not([hidden])');
      const resumed = await page.textContent('#progress');
      check(resumed.startsWith(`Comparison ${n + 1} of`), `resumes after reload: ${resumed}`);
    }
  }
  const [download] = await Promise.all([page.waitForEvent('download'),
    page.click('#export-button')]);
  const file = path.join(work, `answers_${participant}.csv`);
  await download.saveAs(file);
  return file;
}

await page.goto(pageUrl + '?participant=P01');
const fileP01 = await answerAll('P01');
await page.screenshot({path: path.join(work, 'page_done.png')});
// P02 chooses the participant through the start form instead of the link parameter.
await page.goto(pageUrl);
await page.fill('#participant-input', 'P02');
await page.click('#start-button');
await page.waitForSelector('#trial:not([hidden])');
await page.screenshot({path: path.join(work, 'page_trial.png')});
const fileP02 = await answerAll('P02', {reloadAfter: 2});
await browser.close();

// 3. The export holds exactly what was clicked, in order.
for (const [p, file] of [['P01', fileP01], ['P02', fileP02]]) {
  const rows = parseCsv(fs.readFileSync(file, 'utf8'));
  check(rows.length === clicked[p].length && rows.length === 5, `${p}: ${rows.length} rows`);
  rows.forEach((r, i) => {
    check(r.trial_id === clicked[p][i].trial_id && r.answer === clicked[p][i].answer &&
      r.participant === p, `${p} row ${i} matches the click`);
    check(!Number.isNaN(Date.parse(r.answered_at)) && Number(r.response_time_ms) > 0,
      `${p} row ${i} has timestamps`);
  });
}

// 4. The analysis of the export gives the counts of the clicks.
run(cli, ['analyze', fileP01, fileP02, '--key', 'plan/key.json', '-o', 'results']);
const expected = {};
const order = ['natural', 'template', 'mysys'];
for (const p of ['P01', 'P02']) {
  for (const c of clicked[p]) {
    const t = byTrial[c.trial_id];
    if (t.attention_check) continue;
    const [a, b] = [t.left_system, t.right_system].sort((x, y) => order.indexOf(x) - order.indexOf(y));
    const k = a + '|' + b;
    expected[k] = expected[k] || {wins_a: 0, wins_b: 0, ties: 0};
    if (c.answer === 'equal') expected[k].ties++;
    else {
      const winner = c.answer === 'left' ? t.left_system : t.right_system;
      expected[k][winner === a ? 'wins_a' : 'wins_b']++;
    }
  }
}
const pairings = parseCsv(fs.readFileSync(path.join(work, 'results', 'pairings.csv'), 'utf8'));
check(pairings.length === Object.keys(expected).length, 'one row per pairing');
for (const r of pairings) {
  const e = expected[r.system_a + '|' + r.system_b];
  check(e && Number(r.wins_a) === e.wins_a && Number(r.wins_b) === e.wins_b &&
    Number(r.ties) === e.ties, `analysis of ${r.system_a} vs ${r.system_b} matches the clicks`);
}
const summary = JSON.parse(fs.readFileSync(path.join(work, 'results', 'summary.json'), 'utf8'));
check(summary.included_participants === 2, 'nobody excluded (attention checks passed)');
check(fs.existsSync(path.join(work, 'results', 'preferences.png')), 'figure drawn');

console.log(`page test (files in ${work})`);
console.log(`${passes} passed, ${failures} failed`);
process.exit(failures === 0 ? 0 : 1);
