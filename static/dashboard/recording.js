// Plays a visit's recorded frames at the pace they were recorded, with what the robot decided.
const frames = JSON.parse(document.getElementById("frames").textContent);
const image = document.getElementById("frame");
const caption = document.getElementById("caption");
const position = document.getElementById("position");
const play = document.getElementById("play");
let timer = null;

function show(index) {
  const frame = frames[index];
  if (!frame) return;
  image.src = frame.url;
  position.value = index;
  const when = new Date(frame.ts * 1000).toLocaleTimeString();
  const call = frame.call === null ? "no decision" : `call the nurses ${frame.call.toFixed(2)}`;
  const actions = frame.actions.length ? frame.actions.join(", ").replace(/_/g, " ") : "no action";
  const sound = frame.sound_db === null ? "sound not measured" : `${frame.sound_db.toFixed(0)} dB`;
  caption.textContent = `${when}: ${sound}; ${call}; ${actions}`;
}

function stop() {
  clearTimeout(timer);
  timer = null;
  play.textContent = "Play";
}

function next(index) {
  show(index);
  if (index + 1 >= frames.length) return stop();
  // Real time between frames, but never stalls longer than two seconds on a gap.
  const wait = Math.min(2000, Math.max(50, (frames[index + 1].ts - frames[index].ts) * 1000));
  timer = setTimeout(() => next(index + 1), wait);
}

play.addEventListener("click", () => {
  if (timer) return stop();
  play.textContent = "Pause";
  next(Number(position.value));
});
position.addEventListener("input", () => { stop(); show(Number(position.value)); });
show(0);
