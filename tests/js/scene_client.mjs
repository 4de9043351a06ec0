// An independent client of the rig's live view: Foxglove's own WebSocket client
// (@foxglove/ws-protocol) subscribes to the 3D scene and the joint streams, validates every scene
// message against Foxglove's own JSON schemas (@foxglove/schemas, with ajv), and prints what it
// saw as one JSON object for the Python test to judge.
//
//   node scene_client.mjs ws://127.0.0.1:PORT SECONDS
import wsProtocol from "@foxglove/ws-protocol";
import { FrameTransforms, SceneUpdate } from "@foxglove/schemas/jsonschema.js";
import Ajv from "ajv";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const [url, seconds] = [process.argv[2], Number(process.argv[3] ?? "5")];
const ajv = new Ajv({ allErrors: true, strict: false });
const validators = { "foxglove.SceneUpdate": ajv.compile(SceneUpdate),
  "foxglove.FrameTransforms": ajv.compile(FrameTransforms) };
const WANTED = ["/blade_rig/scene", "/blade_rig/transforms", "/joint_states", "/pitch/applied"];

const seen = { schemas: {}, counts: {}, invalid: [], entities: [], joints: [], pitch: [],
  transforms: [], moving: [] };
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const topics = new Map(); // subscription id → channel
const decoder = new TextDecoder();
const nanoseconds = (t) => `${BigInt(t.sec) * 1000000000n + BigInt(t.nsec ?? t.nanosec)}`;

client.on("advertise", (channels) => {
  for (const channel of channels) {
    if (!WANTED.includes(channel.topic)) continue;
    seen.schemas[channel.topic] = { name: channel.schemaName, encoding: channel.encoding };
    topics.set(client.subscribe(channel.id), channel);
  }
});

client.on("message", ({ subscriptionId, data }) => {
  const channel = topics.get(subscriptionId);
  const msg = JSON.parse(decoder.decode(data));
  seen.counts[channel.topic] = (seen.counts[channel.topic] ?? 0) + 1;
  const validate = validators[channel.schemaName];
  if (validate && !validate(msg) && seen.invalid.length < 5) {
    seen.invalid.push({ topic: channel.topic, errors: validate.errors });
  }
  if (channel.topic === "/joint_states") {
    seen.joints.push({ stamp: nanoseconds(msg.header.stamp), position: msg.position });
  } else if (channel.topic === "/pitch/applied") {
    seen.pitch.push({ stamp: nanoseconds(msg.header.stamp), position: msg.position });
  } else if (channel.topic === "/blade_rig/transforms") {
    seen.transforms.push({ stamp: nanoseconds(msg.transforms[0].timestamp),
      frames: Object.fromEntries(msg.transforms.map((t) => [t.child_frame_id,
        { parent: t.parent_frame_id, rotation: t.rotation, stamp: nanoseconds(t.timestamp) }])) });
  } else if (channel.topic === "/blade_rig/scene") {
    for (const e of msg.entities) {
      if (!seen.entities.some((x) => x.id === e.id)) {
        seen.entities.push({ id: e.id, frame: e.frame_id, locked: e.frame_locked,
          kinds: Object.keys(e).filter((k) => Array.isArray(e[k]) && e[k].length && k !== "metadata") });
      }
    }
    const tuft = msg.entities.find((e) => e.id === "tuft_4");
    if (tuft) seen.moving.push({ stamp: nanoseconds(tuft.timestamp), tuft: tuft.arrows[0].pose.orientation });
  }
});

client.on("error", (error) => { console.error(`scene_client: ${error}`); process.exit(2); });
setTimeout(() => {
  client.close();
  process.stdout.write(JSON.stringify(seen), () => process.exit(0)); // a pipe: flushed first
}, seconds * 1000);
