'use strict';
/** The error every failed rpc becomes. */
const { status } = require('@grpc/grpc-js');

/** gRPC status names by numeric code: 3 → "INVALID_ARGUMENT". */
const STATUS_NAMES = Object.freeze(
  Object.fromEntries(
    Object.entries(status)
      .filter(([, code]) => typeof code === 'number')
      .map(([name, code]) => [code, name]),
  ),
);

/**
 * A request the server refused, or a call that failed (unreachable server, deadline).
 * The message is `CODE_NAME: details`.
 */
class SwarmnavError extends Error {
  /**
   * @param {number} code The gRPC status code.
   * @param {string} details The server's message; it names the offending field.
   * @param {ErrorOptions} [options] `cause`: the underlying grpc-js error.
   */
  constructor(code, details, options) {
    const codeName = STATUS_NAMES[code] ?? 'UNKNOWN';
    super(`${codeName}: ${details}`, options);
    this.name = 'SwarmnavError';
    /** @type {number} The gRPC status code, e.g. 3. */
    this.code = code;
    /** @type {string} The status name, e.g. "INVALID_ARGUMENT". */
    this.codeName = codeName;
    /** @type {string} The server's message. */
    this.details = details;
  }
}

/**
 * The SwarmnavError for a grpc-js call error (a ServiceError with code and details).
 * @param {any} error
 * @returns {SwarmnavError}
 */
function errorFromRpc(error) {
  if (error instanceof SwarmnavError) return error;
  const code = typeof error?.code === 'number' ? error.code : status.UNKNOWN;
  const details = typeof error?.details === 'string' ? error.details : String(error?.message ?? error);
  return new SwarmnavError(code, details, { cause: error });
}

module.exports = { STATUS_NAMES, SwarmnavError, errorFromRpc, status };
