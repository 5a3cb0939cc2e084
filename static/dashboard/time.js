// One way to write a time, as the server does (dashboard/timefmt.py): 24-hour, in the
// hospital's time zone (the page's <html data-time-zone>), "16 Dec 2026 13:27:44", "13:27:44",
// "16 Dec 2026", or "3 min ago"; <time data-ago> elements are kept current.
const RNATime = (() => {
  const MONTHS = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
  const zone = () => document.documentElement.dataset.timeZone || "UTC";
  let formatter = null, formatterZone = null;

  function parts(value) {
    if (formatterZone !== zone()) {
      formatterZone = zone();
      formatter = new Intl.DateTimeFormat("en-GB", {
        timeZone: formatterZone, year: "numeric", month: "numeric", day: "numeric",
        hour: "2-digit", minute: "2-digit", second: "2-digit", hourCycle: "h23",
      });
    }
    const out = {};
    for (const part of formatter.formatToParts(new Date(value))) out[part.type] = part.value;
    return out;
  }

  const day = (value) => { const p = parts(value); return `${Number(p.day)} ${MONTHS[Number(p.month) - 1]} ${p.year}`; };
  const clock = (value) => { const p = parts(value); return `${p.hour}:${p.minute}:${p.second}`; };
  const full = (value) => `${day(value)} ${clock(value)}`;

  function ago(value, now = Date.now()) {
    const seconds = (now - new Date(value).getTime()) / 1000;
    if (seconds < 10) return "just now";
    if (seconds < 60) return `${Math.floor(seconds)} s ago`;
    if (seconds < 3600) return `${Math.floor(seconds / 60)} min ago`;
    if (seconds < 86400) return `${Math.floor(seconds / 3600)} h ago`;
    const days = Math.floor(seconds / 86400);
    return `${days} day${days !== 1 ? "s" : ""} ago`;
  }

  function span(first, last) {
    if (day(first) === day(last)) return clock(first) === clock(last) ? clock(first) : `${clock(first)}–${clock(last)}`;
    return `${full(first)} – ${full(last)}`;
  }

  // For plotly's date axes: the wall-clock time at the hospital, "2026-12-16 13:27:44.250".
  function plotted(value) {
    const p = parts(value);
    const ms = String(new Date(value).getMilliseconds()).padStart(3, "0");
    return `${p.year}-${p.month.padStart(2, "0")}-${p.day.padStart(2, "0")} ${p.hour}:${p.minute}:${p.second}.${ms}`;
  }

  // A plotly date axis that writes its ticks and hovers the same way: 24-hour clock, days as
  // "16 Dec 2026" (the points themselves given by plotted()).
  function axis(extra = {}) {
    return {
      type: "date",
      hoverformat: "%-d %b %Y %H:%M:%S",
      tickformatstops: [
        { dtickrange: [null, 60000], value: "%H:%M:%S" },
        { dtickrange: [60000, 86400000], value: "%H:%M" },
        { dtickrange: [86400000, null], value: "%-d %b %Y" },
      ],
      ...extra,
    };
  }

  // A <time> element written the same way the server writes one.
  function element(value, style = "full") {
    const node = document.createElement("time");
    node.dateTime = new Date(value).toISOString();
    if (style === "ago") {
      node.dataset.ago = "";
      node.title = full(value);
    }
    node.textContent = { full, clock, day, ago }[style](value);
    return node;
  }

  function refresh(root = document) {
    root.querySelectorAll("time[data-ago]").forEach((node) => { node.textContent = ago(node.dateTime); });
  }

  setInterval(refresh, 15000);
  return { full, clock, day, ago, span, plotted, axis, element, refresh };
})();
