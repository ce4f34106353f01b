'use strict';
/**
 * Starts a real swarmnav server for the tests: the executable in env SWARMNAV_SERVER,
 * default <repo>/.venv/bin/swarmnav-server, on 127.0.0.1 with a free port.
 */
const fs = require('node:fs');
const path = require('node:path');
const { spawn } = require('node:child_process');

const REPO = path.resolve(__dirname, '../../../..');
const SERVER = process.env.SWARMNAV_SERVER || path.join(REPO, '.venv/bin/swarmnav-server');
const READY = /swarmnav-server listening on (\S+)/;

/**
 * @typedef {object} RunningServer
 * @property {string} address "127.0.0.1:PORT".
 * @property {import('node:child_process').ChildProcess} child
 * @property {() => Promise<number|null>} stop SIGTERM, then the exit code (SIGKILL after 10 s).
 */

/**
 * Start the server; resolves once it printed its address.
 * @param {{args?: string[], timeoutMs?: number}} [options] Extra server arguments.
 * @returns {Promise<RunningServer>}
 */
function startServer({ args = [], timeoutMs = 180_000 } = {}) {
  if (!fs.existsSync(SERVER)) {
    return Promise.reject(new Error(`swarmnav server not found at ${SERVER}: set SWARMNAV_SERVER`));
  }
  const child = spawn(SERVER, ['--host', '127.0.0.1', '--port', '0', ...args], {
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  const exited = new Promise((resolve) => child.once('exit', (code) => resolve(code)));
  let stderr = '';
  child.stderr.setEncoding('utf8');
  child.stderr.on('data', (chunk) => {
    stderr = (stderr + chunk).slice(-4000);
  });
  /** @returns {Promise<number|null>} */
  const stop = async () => {
    if (child.exitCode === null && child.signalCode === null) {
      child.kill('SIGTERM');
      const timer = setTimeout(() => child.kill('SIGKILL'), 10_000);
      await exited;
      clearTimeout(timer);
    }
    return child.exitCode;
  };
  return new Promise((resolve, reject) => {
    let stdout = '';
    let settled = false;
    const fail = (/** @type {string} */ why) => {
      if (settled) return;
      settled = true;
      clearTimeout(timer);
      stop().finally(() => reject(new Error(`${SERVER}: ${why}\n${stderr}`)));
    };
    const timer = setTimeout(() => fail(`not ready within ${timeoutMs} ms`), timeoutMs);
    child.once('error', (error) => fail(error.message));
    child.once('exit', (code, signal) => fail(`exited (${code ?? signal}) before it was ready`));
    child.stdout.setEncoding('utf8');
    child.stdout.on('data', (chunk) => {
      if (settled) return;
      stdout += chunk;
      const match = READY.exec(stdout);
      if (match) {
        settled = true;
        clearTimeout(timer);
        resolve({ address: match[1], child, stop });
      }
    });
  });
}

module.exports = { REPO, SERVER, startServer };
