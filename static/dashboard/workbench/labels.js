// Words for nurses: a label and a unit per input and a label per term, as an alert's reason says
// them; an empty box keeps the word shown in grey (the default).
(() => {
  const form = document.getElementById("words");
  const save = document.getElementById("words-save");
  const status = document.getElementById("words-status");

  function box(name, value, placeholder, label) {
    const input = Object.assign(document.createElement("input"), { name, value: value || "", placeholder });
    input.maxLength = 60;
    const wrap = document.createElement("label");
    wrap.append(label, input);
    return wrap;
  }

  function render(state) {
    form.replaceChildren(...state.variables.filter((v) => v.role === "input").map((variable) => {
      const own = state.labels[variable.name] || {};
      const defaults = state.label_defaults[variable.name];
      const fieldset = document.createElement("fieldset");
      const legend = document.createElement("legend");
      legend.textContent = variable.name;
      fieldset.append(
        legend,
        box(`${variable.name}:label`, own.label, defaults.label, "Name"),
        box(`${variable.name}:unit`, own.unit, defaults.unit || "no unit", "Unit"),
        ...variable.terms.map((term) => box(
          `${variable.name}:terms:${term.name}`,
          (own.terms || {})[term.name],
          defaults.terms[term.name],
          `${term.name} means`,
        )),
      );
      return fieldset;
    }));
  }

  function collect() {
    const labels = {};
    for (const input of form.querySelectorAll("input")) {
      const [variable, key, term] = input.name.split(":");
      const entry = (labels[variable] ||= { terms: {} });
      if (key === "terms") entry.terms[term] = input.value;
      else entry[key] = input.value;
    }
    return labels;
  }

  save.addEventListener("click", async () => {
    const { ok, data } = await Workbench.edit(Workbench.urls.labels, { labels: collect() });
    status.textContent = ok ? "Saved: alerts from this rule base will say these words." : data.error;
  });
  document.addEventListener("draft:state", (event) => render(event.detail));
})();
