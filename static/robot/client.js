// The robot's side of rna.v1 (robot/PROTOCOL.md) in the iPad's browser. robot/simulator.py is
// the same client in Python; this one follows its behaviour, with a real camera and microphone.

const PROTOCOL = "rna.v1";
const SETTINGS_KEY = "rna.robot.settings";
const MIN_BACKOFF_S = 0.5;
const MAX_BACKOFF_S = 8;
const SPEED_CM_S = 50;
const TURN_DEG_S = 90;
const DEADMAN_CHECK_MS = 100;
const MIC_CALIBRATION_DB = 90; // the server's RNA_MIC_CALIBRATION_DB for PCM: dBFS + 90
const MAX_FRAME_WIDTH = 640;
const ERROR_SHOWN_MS = 6000;
// On a slow link frames must not queue behind frames: skip one while this much is unsent.
const MAX_BUFFERED_BYTES = 1024 * 1024;
const CLOSE_BAD_TOKEN = 4401;
const CLOSE_BAD_PROTOCOL = 4400;

const $ = (id) => document.getElementById(id);
const now = () => Date.now() / 1000;

// ------------------------------------------------------------------ settings

const FIELDS = ["serial", "token", "patient", "fps", "fov"];

function loadSettings(form) {
  let saved = {};
  try {
    saved = JSON.parse(localStorage.getItem(SETTINGS_KEY) || "{}");
  } catch {
    saved = {};
  }
  for (const name of FIELDS) {
    if (saved[name] !== undefined && saved[name] !== "") form.elements[name].value = saved[name];
  }
}

function readSettings(form) {
  const values = Object.fromEntries(FIELDS.map((name) => [name, form.elements[name].value.trim()]));
  localStorage.setItem(SETTINGS_KEY, JSON.stringify(values));
  return {
    serial: values.serial,
    token: values.token,
    patient: values.patient,
    fps: Math.min(10, Math.max(0.2, Number(values.fps) || 2)),
    fov: Math.min(170, Math.max(20, Number(values.fov) || 60)),
  };
}

// ------------------------------------------------------------------ senses

class Senses {
  // Camera and microphone; either may be missing (no permission, no device), and the robot
  // then sends what it has rather than inventing the rest.
  constructor(video, canvas, audio) {
    this.video = video;
    this.canvas = canvas;
    this.audio = audio;
    this.analyser = null;
    this.samples = null;
    this.hasCamera = false;
    this.stream = null;
  }

  stop() {
    if (this.stream) this.stream.getTracks().forEach((track) => track.stop());
    this.audio.close();
    this.video.srcObject = null;
  }

  async start() {
    const problems = [];
    let stream = null;
    for (const wanted of [
      { video: { facingMode: "user", width: { ideal: 640 }, height: { ideal: 480 } }, audio: true },
      { video: { facingMode: "user" } },
      { audio: true },
    ]) {
      try {
        stream = await navigator.mediaDevices.getUserMedia(wanted);
        break;
      } catch (error) {
        problems.push(error.message || error.name);
      }
    }
    this.stream = stream;
    if (!stream) {
      return `No camera or microphone: ${problems[0] || "getUserMedia is unavailable"}`;
    }
    if (stream.getVideoTracks().length) {
      this.video.srcObject = stream;
      await this.video.play();
      if (!this.video.videoWidth) {
        await new Promise((resolve) =>
          this.video.addEventListener("loadedmetadata", resolve, { once: true }),
        );
      }
      const scale = Math.min(1, MAX_FRAME_WIDTH / this.video.videoWidth);
      this.canvas.width = Math.round(this.video.videoWidth * scale);
      this.canvas.height = Math.round(this.video.videoHeight * scale);
      this.hasCamera = this.canvas.width >= 16 && this.canvas.height >= 16;
    }
    if (stream.getAudioTracks().length) {
      await this.audio.resume();
      this.analyser = this.audio.createAnalyser();
      this.analyser.fftSize = 2048;
      this.samples = new Float32Array(this.analyser.fftSize);
      this.audio.createMediaStreamSource(stream).connect(this.analyser);
    }
    return this.hasCamera ? null : "No camera: the robot sends sound levels only.";
  }

  soundDb() {
    if (!this.analyser) return null;
    this.analyser.getFloatTimeDomainData(this.samples);
    let sum = 0;
    for (const sample of this.samples) sum += sample * sample;
    const rms = Math.sqrt(sum / this.samples.length);
    if (rms === 0) return 0;
    const db = 20 * Math.log10(rms) + MIC_CALIBRATION_DB;
    return Math.round(Math.min(140, Math.max(0, db)) * 10) / 10;
  }

  jpeg() {
    if (!this.hasCamera) return Promise.resolve(null);
    this.canvas.getContext("2d").drawImage(this.video, 0, 0, this.canvas.width, this.canvas.height);
    return new Promise((resolve) => this.canvas.toBlob(resolve, "image/jpeg", 0.8));
  }
}

// ------------------------------------------------------------------ the base

class SimulatedBase {
  // No Double 2 base is attached to a browser: the drive is simulated and shown, and stops by
  // its deadman when the last drive command expires, exactly as robot/simulator.py's does.
  constructor() {
    this.x = 0;
    this.y = 0;
    this.heading = 0;
    this.throttle = 0;
    this.turn = 0;
    this.driveExpiresAt = 0;
    this.kickstand = "deployed";
    this.poleHeight = 0;
    this.updatedAt = now();
  }

  get moving() {
    return Boolean(this.throttle || this.turn);
  }

  drive(throttle, turn, expiresAt, at) {
    this.tick(at);
    this.kickstand = "retracted";
    this.throttle = throttle;
    this.turn = turn;
    this.driveExpiresAt = expiresAt;
  }

  stop(at) {
    this.tick(at);
    this.throttle = 0;
    this.turn = 0;
  }

  turnBy(degrees, at) {
    this.tick(at);
    this.heading = (((this.heading + degrees) % 360) + 360) % 360;
  }

  tick(at) {
    const movingUntil = this.moving ? Math.min(at, this.driveExpiresAt) : this.updatedAt;
    const dt = Math.max(0, movingUntil - this.updatedAt);
    this.heading = (((this.heading + this.turn * TURN_DEG_S * dt) % 360) + 360) % 360;
    const rad = (this.heading * Math.PI) / 180;
    this.x += this.throttle * SPEED_CM_S * dt * Math.cos(rad);
    this.y += this.throttle * SPEED_CM_S * dt * Math.sin(rad);
    if (at >= this.driveExpiresAt) {
      this.throttle = 0;
      this.turn = 0;
    }
    this.updatedAt = at;
  }

  describe() {
    const state = this.moving ? "moving" : "stopped";
    return (
      `Base (simulated): x ${Math.round(this.x)} cm, y ${Math.round(this.y)} cm, ` +
      `heading ${Math.round(this.heading)}°, ${state}, kickstand ${this.kickstand}, ` +
      `pole ${Math.round(this.poleHeight * 100)}%`
    );
  }
}

// ------------------------------------------------------------------ the face

const MOUTHS = {
  neutral: "M 130 210 L 270 210",
  smile: "M 120 195 Q 200 265 280 195",
};
const FACE_WORDS = { neutral: "The robot looks neutral.", smile: "The robot is smiling." };

function express(expression) {
  const shown = MOUTHS[expression] ? expression : "neutral";
  $("mouth").setAttribute("d", MOUTHS[shown]);
  document.body.dataset.expression = shown;
  $("expression").textContent = FACE_WORDS[shown];
}

function say(text) {
  $("caption").textContent = text;
  if ("speechSynthesis" in window) {
    window.speechSynthesis.cancel();
    window.speechSynthesis.speak(new SpeechSynthesisUtterance(text));
  }
}

function showRecording(on) {
  $("recording").hidden = !on;
  document.body.dataset.recording = String(on);
}

let problemTimer = null;
function showProblem(text) {
  const box = $("problem");
  box.textContent = text;
  box.hidden = false;
  clearTimeout(problemTimer);
  problemTimer = setTimeout(() => {
    box.hidden = true;
  }, ERROR_SHOWN_MS);
}

// ------------------------------------------------------------------ the link

class RobotLink {
  constructor(settings, senses, base) {
    this.settings = settings;
    this.senses = senses;
    this.base = base;
    this.socket = null;
    // Kept across reconnects (not page loads): a resumed session must never see a seq twice.
    this.seq = 0;
    this.session = null;
    this.visit = null;
    this.visitRequest = null;
    this.maxFrameBytes = 512 * 1024;
    this.backoff = MIN_BACKOFF_S;
    this.refused = false;
    this.stopped = false;
    this.encoding = false;
    this.timers = [];
    this.pendingHeartbeats = new Map();
    this.battery = null;
    this.sent = 0;
  }

  start() {
    navigator
      .getBattery?.()
      .then((battery) => {
        this.battery = battery;
      })
      .catch(() => {});
    this.connect();
    this.timers.push(setInterval(() => this.observe(), 1000 / this.settings.fps));
    this.timers.push(setInterval(() => this.checkDeadman(), DEADMAN_CHECK_MS));
  }

  stop() {
    this.stopped = true;
    this.timers.forEach(clearInterval);
    clearInterval(this.heartbeatTimer);
    clearInterval(this.countdown);
    this.base.stop(now());
    if (this.socket) this.socket.close(1000, "the robot was stopped");
  }

  state(name, words) {
    document.body.dataset.connection = name;
    $("connection").textContent = words;
  }

  connect() {
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    this.state("connecting", "Connecting…");
    const socket = new WebSocket(`${scheme}//${location.host}/ws/robot/`, PROTOCOL);
    socket.binaryType = "arraybuffer";
    this.socket = socket;
    socket.addEventListener("open", () => this.hello());
    socket.addEventListener("message", (event) => this.receive(event.data));
    socket.addEventListener("close", (event) => this.closed(socket, event));
  }

  send(op, fields = {}) {
    this.seq += 1;
    const id = `${this.settings.serial.replace(/[^A-Za-z0-9_.:-]/g, "_").slice(0, 40)}-${this.seq}`;
    this.socket.send(JSON.stringify({ op, id, seq: this.seq, ts: now(), ...fields }));
    return id;
  }

  hello() {
    const capabilities = {
      client: "rna-ipad",
      camera_fov_deg: this.settings.fov,
      drive: false,
      models: [],
    };
    if (this.senses.hasCamera) {
      capabilities.frame_width = this.senses.canvas.width;
      capabilities.frame_height = this.senses.canvas.height;
    }
    this.send("hello", {
      robot: this.settings.serial,
      token: this.settings.token,
      session: this.session,
      capabilities,
    });
  }

  receive(data) {
    if (typeof data !== "string") return;
    const message = JSON.parse(data);
    const handler = this[`on_${message.op}`];
    if (handler) handler.call(this, message);
  }

  on_welcome(message) {
    this.session = message.session;
    this.maxFrameBytes = message.max_frame_bytes;
    this.visit = message.visit;
    this.backoff = MIN_BACKOFF_S;
    this.state("connected", "Connected");
    clearInterval(this.heartbeatTimer);
    this.heartbeatTimer = setInterval(() => this.heartbeat(), (message.heartbeat_s || 5) * 1000);
    if (!this.visit) {
      this.visitRequest = this.send("visit", { action: "start", patient: this.settings.patient });
    }
  }

  on_ack(message) {
    if (message.ref && message.ref === this.visitRequest) {
      this.visit = message.visit;
      this.visitRequest = null;
    }
  }

  on_heartbeat(message) {
    const sentAt = this.pendingHeartbeats.get(message.ref);
    this.pendingHeartbeats.delete(message.ref);
    if (sentAt === undefined) return;
    const rtt = Math.min(60000, Math.max(0, performance.now() - sentAt));
    const telemetry = {
      rtt_ms: Math.round(rtt * 10) / 10,
      kickstand: this.base.kickstand,
      pole_height: this.base.poleHeight,
    };
    // The iPad's own battery where the browser tells it (Safari does not): the base has none.
    if (this.battery) telemetry.battery = this.battery.level;
    this.send("telemetry", telemetry);
  }

  on_error(message) {
    if (message.code === "bad_token") {
      this.refused = true;
      this.state("refused", `Refused: ${message.message}. Check the robot's serial and token.`);
      return;
    }
    if (message.ref && message.ref === this.visitRequest) {
      // Without a visit nothing is observed: say so until the set-up is corrected.
      this.visitRequest = null;
      this.state("connected", `Connected, but no visit: ${message.message}`);
    }
    showProblem(`${message.code}: ${message.message}`);
  }

  on_command(message) {
    const command = message.command;
    const at = now();
    if (command.expires_at < at) return; // stale: acting late could be unsafe
    const args = command.args || {};
    switch (command.name) {
      case "drive":
        this.base.drive(args.throttle, args.turn, command.expires_at, at);
        break;
      case "stop":
        this.base.stop(at);
        break;
      case "turn_by":
        this.base.turnBy(args.degrees, at);
        break;
      case "kickstand":
        this.base.kickstand = args.action === "deploy" ? "deployed" : "retracted";
        break;
      case "pole": {
        const step = { up: 0.1, down: -0.1, stop: 0 }[args.action] || 0;
        this.base.poleHeight = Math.min(1, Math.max(0, this.base.poleHeight + step));
        break;
      }
      case "approach":
        // The server steers the approach with drive commands from the face's size in frames.
        $("caption").textContent = `Approaching to ${args.distance_cm} cm…`;
        break;
      case "express":
        express(args.expression);
        break;
      case "speak":
        say(args.text);
        break;
      case "record":
        showRecording(args.action === "start");
        break;
      default:
        break;
    }
    this.showBase();
    this.send("ack", { command: command.id });
  }

  heartbeat() {
    if (this.socket.readyState !== WebSocket.OPEN) return;
    const id = this.send("heartbeat");
    this.pendingHeartbeats.clear();
    this.pendingHeartbeats.set(id, performance.now());
  }

  async observe() {
    const socket = this.socket;
    const ready = socket && socket.readyState === WebSocket.OPEN && this.visit;
    if (!ready || this.encoding || socket.bufferedAmount > MAX_BUFFERED_BYTES) return;
    if (!this.senses.hasCamera && !this.senses.analyser) return;
    this.encoding = true;
    try {
      const blob = await this.senses.jpeg();
      const jpeg = blob && blob.size <= this.maxFrameBytes ? await blob.arrayBuffer() : null;
      // The link may have changed while the frame was encoded; the header and its frame must
      // go out together on one socket, with nothing between them.
      if (socket !== this.socket || socket.readyState !== WebSocket.OPEN || !this.visit) return;
      this.send("observation", { frame: jpeg ? "frame" : "none", sound_db: this.senses.soundDb() });
      if (jpeg) socket.send(jpeg);
      this.sent += 1;
      document.body.dataset.observations = String(this.sent);
    } finally {
      this.encoding = false;
    }
  }

  checkDeadman() {
    this.base.tick(now());
    this.showBase();
  }

  showBase() {
    $("drive").textContent = this.base.describe();
    document.body.dataset.moving = String(this.base.moving);
    document.body.dataset.x = this.base.x.toFixed(1);
  }

  closed(socket, event) {
    if (socket !== this.socket) return;
    this.base.stop(now()); // the deadman: a dropped link stops the base at once
    this.showBase();
    clearInterval(this.heartbeatTimer);
    this.visitRequest = null;
    if (this.stopped) return;
    if (event.code === CLOSE_BAD_TOKEN) this.refused = true;
    if (this.refused) {
      if (document.body.dataset.connection !== "refused") {
        this.state("refused", "Refused: the server did not accept this robot's serial and token.");
      }
      return;
    }
    if (event.code === CLOSE_BAD_PROTOCOL) {
      this.state("refused", "Refused: the server does not speak rna.v1.");
      return;
    }
    this.reconnectIn(this.backoff);
    this.backoff = Math.min(MAX_BACKOFF_S, this.backoff * 2);
  }

  reconnectIn(seconds) {
    const due = performance.now() + seconds * 1000;
    const show = () => {
      const left = Math.max(0, (due - performance.now()) / 1000);
      this.state("reconnecting", `Connection lost: reconnecting in ${left.toFixed(1)} s`);
    };
    show();
    clearInterval(this.countdown);
    this.countdown = setInterval(show, 100);
    setTimeout(() => {
      clearInterval(this.countdown);
      if (!this.stopped) this.connect();
    }, seconds * 1000);
  }
}

// ------------------------------------------------------------------ the page

let link = null;
let senses = null;

async function begin(event) {
  event.preventDefault();
  const form = event.target;
  const settings = readSettings(form);
  $("connect").disabled = true;
  $("setup-problem").textContent = "Starting the camera and microphone…";
  // Safari lets a page make sound only from a tap: the audio context and speech synthesis
  // are opened here, in the Connect tap, before anything is awaited.
  const audio = new (window.AudioContext || window.webkitAudioContext)();
  audio.resume();
  if ("speechSynthesis" in window) window.speechSynthesis.speak(new SpeechSynthesisUtterance(""));
  senses = new Senses($("camera"), $("frame"), audio);
  const problem = await senses.start();
  $("setup-problem").textContent = "";
  $("connect").disabled = false;
  form.hidden = true;
  $("robot").hidden = false;
  if (problem) showProblem(problem);
  express("neutral");
  showRecording(false);
  try {
    // Keep the iPad's screen on: the face is the robot.
    await navigator.wakeLock?.request("screen");
  } catch {
    // Not granted (battery saver, older Safari): the ward sets auto-lock off instead.
  }
  link = new RobotLink(settings, senses, new SimulatedBase());
  link.showBase();
  link.start();
}

function backToSetup() {
  if (link) link.stop();
  link = null;
  if (senses) senses.stop();
  senses = null;
  document.body.dataset.connection = "idle";
  $("robot").hidden = true;
  $("setup").hidden = false;
}

const form = $("setup");
loadSettings(form);
form.addEventListener("submit", begin);
$("disconnect").addEventListener("click", backToSetup);
