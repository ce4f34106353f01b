'use strict';
/**
 * Throwaway TLS files for the tests: a CA, a server certificate it signed for
 * 127.0.0.1 / ::1 / localhost, and an unrelated CA. Made with `openssl` when it is on
 * PATH, else with the repository's tests/tls_certs.py (the `cryptography` package) run
 * by the Python next to SWARMNAV_SERVER.
 */
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const { spawnSync } = require('node:child_process');
const { REPO, SERVER } = require('./server');

/**
 * @typedef {object} Certs
 * @property {string} dir Delete it when done.
 * @property {string} ca
 * @property {string} cert
 * @property {string} key
 * @property {string} otherCa
 */

/** @param {string} command @param {string[]} args @param {string} cwd */
function run(command, args, cwd) {
  const done = spawnSync(command, args, { cwd, encoding: 'utf8', timeout: 60_000 });
  if (done.status !== 0) {
    throw new Error(`${command} ${args.join(' ')} failed (${done.status ?? done.error}):\n${done.stderr}`);
  }
}

function haveOpenssl() {
  const probe = spawnSync('openssl', ['version'], { encoding: 'utf8' });
  return probe.status === 0;
}

/** @param {string} dir */
function withOpenssl(dir) {
  const ec = ['-newkey', 'ec', '-pkeyopt', 'ec_paramgen_curve:prime256v1', '-nodes'];
  const caExt = ['-addext', 'basicConstraints=critical,CA:TRUE', '-addext', 'keyUsage=critical,keyCertSign,cRLSign'];
  run('openssl', ['req', '-x509', ...ec, '-keyout', 'ca.key', '-out', 'ca.pem', '-days', '2', '-subj', '/CN=swarmnav test CA', ...caExt], dir);
  run('openssl', ['req', '-x509', ...ec, '-keyout', 'other-ca.key', '-out', 'other-ca.pem', '-days', '2', '-subj', '/CN=swarmnav unrelated CA', ...caExt], dir);
  run('openssl', ['req', ...ec, '-keyout', 'server-key.pem', '-out', 'server.csr', '-subj', '/CN=localhost'], dir);
  fs.writeFileSync(
    path.join(dir, 'server.ext'),
    'subjectAltName=DNS:localhost,IP:127.0.0.1,IP:::1\nbasicConstraints=critical,CA:FALSE\nextendedKeyUsage=serverAuth\n',
  );
  const serial = `0x${require('node:crypto').randomBytes(8).toString('hex')}`;
  run('openssl', ['x509', '-req', '-in', 'server.csr', '-CA', 'ca.pem', '-CAkey', 'ca.key', '-set_serial', serial, '-days', '2', '-extfile', 'server.ext', '-out', 'server.pem'], dir);
}

/** @param {string} dir */
function withPython(dir) {
  run(path.join(path.dirname(SERVER), 'python'), [path.join(REPO, 'tests', 'tls_certs.py'), dir], dir);
}

/** @returns {Certs} */
function makeCerts() {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'swarmnav-certs-'));
  if (haveOpenssl() && process.env.SWARMNAV_TEST_CERTS !== 'python') withOpenssl(dir);
  else withPython(dir);
  for (const name of ['server-key.pem', 'ca.key', 'other-ca.key']) {
    if (fs.existsSync(path.join(dir, name))) fs.chmodSync(path.join(dir, name), 0o600);
  }
  return {
    dir,
    ca: path.join(dir, 'ca.pem'),
    cert: path.join(dir, 'server.pem'),
    key: path.join(dir, 'server-key.pem'),
    otherCa: path.join(dir, 'other-ca.pem'),
  };
}

module.exports = { makeCerts };
