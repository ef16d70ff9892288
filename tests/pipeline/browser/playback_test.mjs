// Every MP4 of a render-compare segment loads and plays to the end in headless Chromium
// (Debian's /usr/bin/chromium, driven by playwright-core), reporting the duration the
// manifest promises.
//   node playback_test.mjs --dir OUT/segment_000 --playwright DIR_WITH_node_modules
import fs from 'node:fs';
import os from 'node:os';
import {createRequire} from 'node:module';
import path from 'node:path';
import {pathToFileURL} from 'node:url';

const args = process.argv.slice(2);
const opt = (name) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : undefined;
};
const dir = path.resolve(opt('--dir'));
const require = createRequire(path.join(path.resolve(opt('--playwright')), 'package.json'));
const {chromium} = require('playwright-core');

const manifest = JSON.parse(fs.readFileSync(path.join(dir, 'manifest.json'), 'utf8'));
const expected = manifest.segment.video_duration_s;
const videos = manifest.files.filter((f) => f.file.endsWith('.mp4')).map((f) => f.file);

let passes = 0;
let failures = 0;
const check = (cond, what) => {
  if (cond) {
    passes++;
  } else {
    failures++;
    console.error('FAILED: ' + what);
  }
};

const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync',
         '--autoplay-policy=no-user-gesture-required'],
});
try {
  const page = await browser.newPage();
  for (const name of videos) {
    // A file:// page, as the study page is opened from the file system.
    const url = pathToFileURL(path.join(dir, name)).href;
    const html = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'hw-play-')), 'play.html');
    fs.writeFileSync(html, `<video id="v" muted playsinline preload="auto" src="${url}"></video>`);
    await page.goto(pathToFileURL(html).href);
    const result = await page.evaluate(async () => {
      const v = document.getElementById('v');
      return await new Promise((resolve) => {
        const timer = setTimeout(() => resolve({error: 'timeout', t: v.currentTime}), 60000);
        v.addEventListener('error', () => {
          clearTimeout(timer);
          resolve({error: 'media error ' + (v.error ? v.error.code : '?')});
        });
        v.addEventListener('ended', () => {
          clearTimeout(timer);
          resolve({duration: v.duration, t: v.currentTime, w: v.videoWidth, h: v.videoHeight});
        });
        const start = () => {
          v.playbackRate = 4;
          v.play().catch((e) => resolve({error: 'play: ' + e}));
        };
        if (v.readyState >= 1) {
          start();
        } else {
          v.addEventListener('loadedmetadata', start);
        }
      });
    });
    check(!result.error, `${name} plays (${result.error || 'ok'})`);
    if (!result.error) {
      check(Math.abs(result.duration - expected) <= 1 / 25 + 0.03,
            `${name} duration ${result.duration} s, manifest says ${expected} s`);
      check(result.t >= expected - 1 / 25, `${name} played to ${result.t} s of ${expected} s`);
      check(result.w > 0 && result.h === 360, `${name} is ${result.w}x${result.h}`);
      console.log(`${name}: played to the end, ${result.duration.toFixed(3)} s, ` +
                  `${result.w}x${result.h}`);
    }
  }
} finally {
  await browser.close();
}
console.log(`${passes} passed, ${failures} failed`);
process.exit(failures === 0 ? 0 : 1);
