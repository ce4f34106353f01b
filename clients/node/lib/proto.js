'use strict';
/**
 * Loads the swarmnav.v1 contract from the repository's `proto/` folder at run time
 * (no generated code, no copy of the .proto files).
 */
const fs = require('node:fs');
const path = require('node:path');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');

/** The repository's proto folder, relative to this file. */
const DEFAULT_PROTO_DIR = path.resolve(__dirname, '../../../proto');
const PROTO_FILE = 'swarmnav/v1/simulator.proto';
const PACKAGE = 'swarmnav.v1';

/**
 * How messages become JS objects: camelCase field names, 64-bit integers as Number,
 * enums by name, unset scalars as their default, the set member of a oneof named in a
 * virtual field, bytes as Buffer.
 */
const LOADER_OPTIONS = Object.freeze({
  keepCase: false,
  longs: Number,
  enums: String,
  defaults: true,
  oneofs: true,
  bytes: Buffer,
});

/**
 * @typedef {object} Protocol
 * @property {string} protoDir The folder the contract was read from.
 * @property {import('@grpc/proto-loader').PackageDefinition} definition Every type of
 *   the contract, keyed by full name ("swarmnav.v1.WorldConfig").
 * @property {typeof import('@grpc/grpc-js').Client} SimulatorService The service's
 *   client constructor.
 */

/** @type {Map<string, Protocol>} */
const loaded = new Map();

/**
 * The proto folder to use: `protoDir`, else env SWARMNAV_PROTO_DIR, else the repository's.
 * @param {string} [protoDir]
 * @returns {string}
 */
function resolveProtoDir(protoDir) {
  return path.resolve(protoDir || process.env.SWARMNAV_PROTO_DIR || DEFAULT_PROTO_DIR);
}

/**
 * The contract read from `protoDir` (see {@link resolveProtoDir}); loaded once per folder.
 * @param {string} [protoDir]
 * @returns {Protocol}
 */
function loadProtocol(protoDir) {
  const dir = resolveProtoDir(protoDir);
  let protocol = loaded.get(dir);
  if (protocol === undefined) {
    const file = path.join(dir, PROTO_FILE);
    if (!fs.existsSync(file)) {
      throw new Error(`swarmnav contract not found: ${file} (set protoDir or SWARMNAV_PROTO_DIR)`);
    }
    const definition = protoLoader.loadSync(PROTO_FILE, { ...LOADER_OPTIONS, includeDirs: [dir] });
    const { SimulatorService } = grpc.loadPackageDefinition(definition).swarmnav.v1;
    protocol = { protoDir: dir, definition, SimulatorService };
    loaded.set(dir, protocol);
  }
  return protocol;
}

/**
 * The descriptor of message or enum `typeName` ("WorldConfig" or ".swarmnav.v1.WorldConfig").
 * @param {import('@grpc/proto-loader').PackageDefinition} definition
 * @param {string} typeName
 * @returns {any} A DescriptorProto (`.field`) or EnumDescriptorProto (`.value`).
 */
function typeDescriptor(definition, typeName) {
  const name = typeName.replace(/^\./, '');
  const entry = definition[name.includes('.') ? name : `${PACKAGE}.${name}`];
  if (entry === undefined || !('type' in entry)) {
    throw new Error(`type ${typeName} is not in the swarmnav contract`);
  }
  return entry.type;
}

module.exports = { DEFAULT_PROTO_DIR, LOADER_OPTIONS, loadProtocol, resolveProtoDir, typeDescriptor };
