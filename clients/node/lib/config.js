'use strict';
/**
 * WorldConfig as plain data ⇄ the message objects of @grpc/proto-loader, driven by the
 * contract's descriptors. Keys are the camelCase field names ("rayRange"; snake_case
 * "ray_range" is accepted too); enums by their short lower-case name ("radians"),
 * as the Python client writes them.
 */
const { typeDescriptor } = require('./proto');

const INTEGER_RANGES = Object.freeze({
  TYPE_UINT32: [0, 2 ** 32 - 1],
  TYPE_INT32: [-(2 ** 31), 2 ** 31 - 1],
  TYPE_FIXED32: [0, 2 ** 32 - 1],
  TYPE_SINT32: [-(2 ** 31), 2 ** 31 - 1],
  TYPE_SFIXED32: [-(2 ** 31), 2 ** 31 - 1],
});

/**
 * "ray_range" → "rayRange" (proto-loader's field names).
 * @param {string} key
 * @returns {string}
 */
function camelCase(key) {
  return key.replace(/_([a-z0-9])/g, (_, letter) => letter.toUpperCase());
}

/**
 * The prefix of an enum's value names: "TURN_UNIT_" for TurnUnit.
 * @param {any} enumType An EnumDescriptorProto.
 * @returns {string}
 */
function enumPrefix(enumType) {
  return enumType.value[0].name.replace(/UNSPECIFIED$/, '');
}

/**
 * The wire name of an enum value given by short name ("radians") or wire name.
 * @param {any} enumType
 * @param {unknown} value
 * @param {string} path For messages, e.g. "config.turnUnit".
 * @returns {string}
 */
function enumName(enumType, value, path) {
  const prefix = enumPrefix(enumType);
  const names = enumType.value.slice(1).map((/** @type {any} */ v) => v.name);
  if (typeof value === 'string') {
    const upper = value.toUpperCase();
    const name = upper.startsWith(prefix) ? upper : prefix + upper;
    if (names.includes(name)) return name;
  }
  const known = names.map((/** @type {string} */ n) => n.slice(prefix.length).toLowerCase());
  throw new RangeError(`${path}: expected one of ${known.join(', ')}, got ${JSON.stringify(value)}`);
}

/**
 * Check `values` against message type `typeName` and return the object proto-loader sends.
 * @param {import('@grpc/proto-loader').PackageDefinition} definition
 * @param {string} typeName e.g. "WorldConfig".
 * @param {unknown} values Plain data, e.g. `{rayRange: 20, turnUnit: 'radians', rewards: {step: 0}}`.
 * @param {string} path Name of `values` in error messages ("config").
 * @returns {Record<string, unknown>}
 * @throws {TypeError} Not an object, an unknown key, or a value of the wrong type.
 * @throws {RangeError} An integer or enum value out of range.
 */
function messageFromPlain(definition, typeName, values, path) {
  if (values === null || typeof values !== 'object' || Array.isArray(values)) {
    throw new TypeError(`${path}: expected an object, got ${values === null ? 'null' : typeof values}`);
  }
  const fields = typeDescriptor(definition, typeName).field;
  /** @type {Record<string, unknown>} */
  const message = {};
  for (const [key, value] of Object.entries(values)) {
    const name = camelCase(key);
    const where = `${path}.${key}`;
    const field = fields.find((/** @type {any} */ f) => f.name === name);
    if (field === undefined) {
      const known = fields.map((/** @type {any} */ f) => f.name).join(', ');
      throw new TypeError(`${where}: unknown key (known: ${known})`);
    }
    message[name] = fieldFromPlain(definition, field, value, where);
  }
  return message;
}

/**
 * One checked field value (see {@link messageFromPlain}).
 * @param {import('@grpc/proto-loader').PackageDefinition} definition
 * @param {any} field A FieldDescriptorProto.
 * @param {unknown} value
 * @param {string} where
 * @returns {unknown}
 */
function fieldFromPlain(definition, field, value, where) {
  switch (field.type) {
    case 'TYPE_MESSAGE':
      return messageFromPlain(definition, field.typeName, value, where);
    case 'TYPE_ENUM':
      return enumName(typeDescriptor(definition, field.typeName), value, where);
    case 'TYPE_BOOL':
      if (typeof value !== 'boolean') throw new TypeError(`${where}: expected a boolean, got ${JSON.stringify(value)}`);
      return value;
    case 'TYPE_DOUBLE':
    case 'TYPE_FLOAT':
      if (typeof value !== 'number') throw new TypeError(`${where}: expected a number, got ${JSON.stringify(value)}`);
      return value;
    default: {
      const range = INTEGER_RANGES[/** @type {keyof INTEGER_RANGES} */ (field.type)];
      if (range === undefined) throw new TypeError(`${where}: fields of ${field.type} are not supported`);
      if (typeof value !== 'number' || !Number.isInteger(value)) {
        throw new TypeError(`${where}: expected an integer, got ${JSON.stringify(value)}`);
      }
      if (value < range[0] || value > range[1]) {
        throw new RangeError(`${where}: must be in [${range[0]}, ${range[1]}], got ${value}`);
      }
      return value;
    }
  }
}

/**
 * The set fields of a decoded message as plain data; enums by short lower-case name,
 * unset enums and unset optional fields left out.
 * @param {import('@grpc/proto-loader').PackageDefinition} definition
 * @param {string} typeName
 * @param {Record<string, any>} message As proto-loader decodes it.
 * @returns {Record<string, unknown>}
 */
function plainFromMessage(definition, typeName, message) {
  /** @type {Record<string, unknown>} */
  const values = {};
  for (const field of typeDescriptor(definition, typeName).field) {
    const value = message[field.name];
    if (value === undefined || value === null) continue;
    if (field.type === 'TYPE_MESSAGE') {
      values[field.name] = plainFromMessage(definition, field.typeName, value);
    } else if (field.type === 'TYPE_ENUM') {
      const enumType = typeDescriptor(definition, field.typeName);
      const prefix = enumPrefix(enumType);
      if (value !== enumType.value[0].name && typeof value === 'string') {
        values[field.name] = value.slice(prefix.length).toLowerCase();
      }
    } else {
      values[field.name] = value;
    }
  }
  return values;
}

module.exports = { messageFromPlain, plainFromMessage };
