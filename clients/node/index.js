'use strict';
/** swarmnav-client: the Node.js client of the swarmnav simulator (gRPC, swarmnav.v1). */
const { SwarmnavClient } = require('./lib/client');
const { StepStream } = require('./lib/stream');
const { SwarmnavError } = require('./lib/errors');
const { DEFAULT_PROTO_DIR, loadProtocol } = require('./lib/proto');
const {
  TensorError, decodeTensor, encodeActions, encodeAgentIds, encodeVelocities, halfToFloat,
} = require('./lib/tensors');

module.exports = {
  SwarmnavClient,
  StepStream,
  SwarmnavError,
  TensorError,
  DEFAULT_PROTO_DIR,
  loadProtocol,
  decodeTensor,
  encodeActions,
  encodeAgentIds,
  encodeVelocities,
  halfToFloat,
};
