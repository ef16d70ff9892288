// headwarp A/B test page logic. Data: window.HEADWARP_STUDY from study_data.js (written by
// `headwarp stimuli plan`): {study, question, allow_equal, layout, participants: {id: [trial]}},
// a trial being {trial_id, left, right} (two videos) or {trial_id, video} (one composite).
//
// Rules the page enforces: both videos start together (and are kept within 0.1 s of each
// other while playing); replays are allowed; the answer buttons stay disabled until every
// video of the trial has played to its end at least once; each answer is stored at once in
// localStorage with ISO-8601 timestamps, so a reload resumes where the participant stopped;
// "Download answers" exports everything as CSV for `headwarp analyze`.
(function () {
  'use strict';
  const study = window.HEADWARP_STUDY;
  const $ = (id) => document.getElementById(id);
  const COLUMNS = ['study', 'participant', 'position', 'trial_id', 'answer', 'left_video',
    'right_video', 'video', 'shown_at', 'answered_at', 'response_time_ms', 'plays'];

  let participant = null;
  let trials = [];
  let answers = [];
  let current = null;  // {trial, position, shownAt, plays, watched: Map(video -> bool)}

  function storageKey() { return 'headwarp:' + study.study + ':' + participant; }
  function load() {
    try { answers = JSON.parse(localStorage.getItem(storageKey()) || '[]'); } catch (e) { answers = []; }
  }
  function save() {
    localStorage.setItem(storageKey(), JSON.stringify(answers));
    $('saved-count').textContent = answers.length + ' answer(s) saved in this browser';
  }
  function fileName(path) { return path ? path.substring(path.lastIndexOf('/') + 1) : ''; }

  function csvField(v) {
    const s = String(v === undefined || v === null ? '' : v);
    return /[",\n\r]/.test(s) ? '"' + s.replace(/"/g, '""') + '"' : s;
  }
  function toCsv() {
    const lines = [COLUMNS.join(',')];
    for (const a of answers) lines.push(COLUMNS.map((c) => csvField(a[c])).join(','));
    return lines.join('\n') + '\n';
  }
  function exportCsv() {
    const blob = new Blob([toCsv()], {type: 'text/csv'});
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = 'answers_' + study.study + '_' + (participant || 'unknown') + '.csv';
    document.body.appendChild(a);
    a.click();
    setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  }

  function show(section) {
    for (const id of ['start', 'trial', 'done']) $(id).hidden = id !== section;
  }

  function videosOf(trial) {
    return trial.video ? [$('video-composite')] : [$('video-left'), $('video-right')];
  }

  function setAnswerEnabled(enabled) {
    for (const b of document.querySelectorAll('button.answer')) b.disabled = !enabled;
  }

  function updateWatched() {
    const all = [...current.watched.values()].every((w) => w);
    setAnswerEnabled(all);
    $('watch-hint').textContent = all ? 'You may answer now, or replay the videos.' :
      'Watch both videos to the end to answer. You may replay them.';
  }

  function nextTrial() {
    const done = new Set(answers.map((a) => a.trial_id));
    const position = trials.findIndex((t) => !done.has(t.trial_id));
    if (position < 0) { show('done'); return; }
    const trial = trials[position];
    current = {trial, position, shownAt: new Date(), plays: 0, watched: new Map()};
    $('progress').textContent = 'Comparison ' + (position + 1) + ' of ' + trials.length;
    $('question').textContent = study.question;
    $('videos').hidden = !!trial.video;
    $('composite').hidden = !trial.video;
    if (trial.video) {
      $('video-composite').src = trial.video;
    } else {
      $('video-left').src = trial.left;
      $('video-right').src = trial.right;
    }
    for (const v of videosOf(trial)) { v.load(); current.watched.set(v.id, false); }
    setAnswerEnabled(false);
    updateWatched();
    show('trial');
  }

  function whenReady(v) {
    if (v.readyState >= 3) return Promise.resolve();
    return new Promise((resolve, reject) => {
      v.addEventListener('canplay', resolve, {once: true});
      v.addEventListener('error', () => reject(new Error('cannot load ' + v.src)), {once: true});
    });
  }

  // Synchronised start: rewind all, wait until every video can play, then start them in the
  // same task so they begin within one frame of each other.
  async function playAll() {
    if (!current) return;
    const vids = videosOf(current.trial);
    for (const v of vids) { v.pause(); v.currentTime = 0; }
    try {
      await Promise.all(vids.map(whenReady));
      await Promise.all(vids.map((v) => v.play()));
      current.plays += 1;
    } catch (e) {
      $('watch-hint').textContent = 'The videos could not be played: ' + e.message;
    }
  }

  function keepInSync() {
    if (!current || current.trial.video) return;
    const l = $('video-left'), r = $('video-right');
    if (!l.paused && !r.paused && Math.abs(l.currentTime - r.currentTime) > 0.1) {
      r.currentTime = l.currentTime;
    }
  }

  function onEnded(event) {
    if (!current || !current.watched.has(event.target.id)) return;
    current.watched.set(event.target.id, true);
    updateWatched();
  }

  function answer(value) {
    if (!current || ![...current.watched.values()].every((w) => w)) return;
    const t = current.trial;
    const now = new Date();
    for (const v of videosOf(t)) v.pause();
    answers.push({
      study: study.study, participant, position: current.position, trial_id: t.trial_id,
      answer: value, left_video: fileName(t.left), right_video: fileName(t.right),
      video: fileName(t.video), shown_at: current.shownAt.toISOString(),
      answered_at: now.toISOString(), response_time_ms: now - current.shownAt,
      plays: current.plays,
    });
    save();
    nextTrial();
  }

  function begin(id) {
    if (!study || !study.participants[id]) {
      $('start-error').textContent = 'Unknown participant ID "' + id + '".';
      show('start');
      return;
    }
    participant = id;
    trials = study.participants[id];
    load();
    save();
    nextTrial();
  }

  function init() {
    $('answer-equal').hidden = !study || !study.allow_equal;
    for (const id of ['video-left', 'video-right', 'video-composite']) {
      $(id).addEventListener('ended', onEnded);
      $(id).addEventListener('timeupdate', keepInSync);
    }
    for (const b of document.querySelectorAll('button.answer')) {
      b.addEventListener('click', () => answer(b.dataset.answer));
    }
    $('play-button').addEventListener('click', playAll);
    $('export-button').addEventListener('click', exportCsv);
    $('start-form').addEventListener('submit', (e) => {
      e.preventDefault();
      begin($('participant-input').value.trim());
    });
    if (!study) {
      $('start-error').textContent = 'study_data.js is missing: re-run headwarp stimuli plan.';
      show('start');
      return;
    }
    const fromUrl = new URLSearchParams(window.location.search).get('participant');
    if (fromUrl) begin(fromUrl); else show('start');
  }

  window.headwarpPage = {toCsv, answers: () => answers.slice()};
  init();
})();
