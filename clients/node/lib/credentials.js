'use strict';
/**
 * The shared token and TLS of a connection, as the Python client reads them.
 *
 * Token sources, the first given wins: the `tokenFile` option, the `token` option, the
 * file in env SWARMNAV_TOKEN_FILE, the token in env SWARMNAV_TOKEN (both options at
 * once is an error). A token file holds one token (blank lines and `#` comments are
 * skipped, surrounding whitespace dropped). A token is 16 to 1024 characters of RFC
 * 6750's b64token alphabet (A-Z a-z 0-9 - . _ ~ + /, then = padding). It is sent with
 * every call as metadata `authorization: Bearer <token>`. No error message holds a token.
 */
const fs = require('node:fs');
const grpc = require('@grpc/grpc-js');

const TOKEN_FILE_ENV = 'SWARMNAV_TOKEN_FILE';
const TOKEN_ENV = 'SWARMNAV_TOKEN';
const MIN_TOKEN_CHARS = 16;
const MAX_TOKEN_CHARS = 1024;
const MAX_FILE_BYTES = 1 << 20;
const B64TOKEN = /^[A-Za-z0-9\-._~+/]+=*$/;

/**
 * @param {unknown} token
 * @param {string} where Names the source in errors.
 * @returns {string}
 */
function checkToken(token, where) {
  if (typeof token !== 'string') throw new TypeError(`${where}: expected a string token, got ${typeof token}`);
  if (token.length < MIN_TOKEN_CHARS || token.length > MAX_TOKEN_CHARS) {
    throw new RangeError(
      `${where}: a token is ${MIN_TOKEN_CHARS} to ${MAX_TOKEN_CHARS} characters, this one has ${token.length}`,
    );
  }
  if (!B64TOKEN.test(token)) {
    throw new RangeError(`${where}: a token holds only A-Z a-z 0-9 - . _ ~ + / (then = padding); this one has other characters`);
  }
  return token;
}

/**
 * @param {string} path
 * @param {string} what Names the option or env var in errors.
 * @returns {string} The one token of the file.
 */
function readTokenFile(path, what) {
  const where = `${what} ${path}`;
  let data;
  try {
    if (fs.statSync(path).size > MAX_FILE_BYTES) throw new RangeError(`${where}: larger than ${MAX_FILE_BYTES} bytes`);
    data = fs.readFileSync(path, 'utf8');
  } catch (error) {
    if (error instanceof RangeError) throw error;
    throw new Error(`${where}: cannot read it (${/** @type {any} */ (error).code ?? 'error'})`);
  }
  const tokens = [];
  data.split(/\r?\n/).forEach((raw, index) => {
    const line = raw.trim();
    if (line !== '' && !line.startsWith('#')) tokens.push(checkToken(line, `${where} line ${index + 1}`));
  });
  if (tokens.length !== 1) {
    throw new RangeError(
      tokens.length === 0
        ? `${where}: holds no token (it is empty, or only blank lines and # comments)`
        : `${where}: holds ${tokens.length} tokens; a client's token file holds one`,
    );
  }
  return tokens[0];
}

/**
 * The token to send, by the precedence above; null when no source gives one.
 * @param {{token?: string, tokenFile?: string}} options
 * @param {Record<string, string|undefined>} [env]
 * @returns {string|null}
 */
function resolveToken({ token, tokenFile }, env = process.env) {
  if (token !== undefined && tokenFile !== undefined) throw new TypeError('token, tokenFile: give one, not both');
  if (tokenFile !== undefined) return readTokenFile(tokenFile, 'tokenFile');
  if (token !== undefined) return checkToken(token, 'token');
  if (env[TOKEN_FILE_ENV]) return readTokenFile(/** @type {string} */ (env[TOKEN_FILE_ENV]), TOKEN_FILE_ENV);
  if (env[TOKEN_ENV]) return checkToken(env[TOKEN_ENV], TOKEN_ENV);
  return null;
}

/**
 * TLS trusting the PEM CA file `tlsCa`, else plaintext.
 * @param {{tlsCa?: string, tlsServerName?: string}} options
 * @returns {{credentials: grpc.ChannelCredentials, channelOptions: Record<string, string>}}
 */
function channelCredentials({ tlsCa, tlsServerName }) {
  if (tlsCa === undefined) {
    if (tlsServerName !== undefined) throw new TypeError('tlsServerName: needs tlsCa (TLS)');
    return { credentials: grpc.credentials.createInsecure(), channelOptions: {} };
  }
  let roots;
  try {
    roots = fs.readFileSync(tlsCa);
  } catch (error) {
    throw new Error(`tlsCa ${tlsCa}: cannot read it (${/** @type {any} */ (error).code ?? 'error'})`);
  }
  if (!/-----BEGIN [A-Z0-9 ]*CERTIFICATE-----/.test(roots.toString('latin1'))) {
    throw new RangeError(`tlsCa ${tlsCa}: no PEM '-----BEGIN ...CERTIFICATE-----' block in it`);
  }
  const channelOptions = tlsServerName === undefined ? {} : { 'grpc.ssl_target_name_override': tlsServerName };
  return { credentials: grpc.credentials.createSsl(roots), channelOptions };
}

module.exports = { TOKEN_ENV, TOKEN_FILE_ENV, channelCredentials, checkToken, readTokenFile, resolveToken };
