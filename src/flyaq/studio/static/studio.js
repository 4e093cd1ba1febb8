// flyaq studio: the browser side. It draws and sends edits; the server validates, plans and checks.
//
// Static code, the same for every mission: model text (names, classes, problem lines) arrives as JSON and enters
// the page only through textContent / text nodes / option labels, never as HTML or code. Forms are made from the
// class schemas the server sends (GET /api/classes), so a class added by an extension gets its form with no code
// here. Every change is one POST of edit operations; the answer is the whole new state, drawn anew.
(function () {
  "use strict";

  var S = { model: null, problems: [], classes: {}, selected: "/", tool: "select", plan: null, flight: null,
            hidden: {}, dirty: false };
  var COORD = "mml!Coordinate";

  // -- small helpers ------------------------------------------------------------------------------------------
  function $(id) { return document.getElementById(id); }
  function el(tag, text, className) {
    var e = document.createElement(tag);
    if (text !== undefined && text !== null) { e.textContent = String(text); }
    if (className) { e.className = className; }
    return e;
  }
  function clear(node) { while (node.firstChild) { node.removeChild(node.firstChild); } }
  function status(text, isError) {
    var s = $("status");
    s.textContent = text || "";
    s.className = isError ? "error" : "";
  }
  function api(path, body) {
    var opts = { method: body === undefined ? "GET" : "POST", credentials: "same-origin", headers: {} };
    if (body !== undefined) {
      opts.headers["Content-Type"] = "application/json";
      opts.body = JSON.stringify(body);
    }
    return fetch(path, opts).then(function (r) {
      return r.json().then(function (j) {
        if (!r.ok) {
          var err = new Error(j.error || ("HTTP " + r.status));
          err.data = j;
          err.status = r.status;
          throw err;
        }
        return j;
      });
    });
  }
  function elements() { return S.model ? S.model.elements : {}; }
  function element(id) { return elements()[id]; }
  function schema(cid) { return S.classes[cid] || { features: [], lineage: [cid] }; }
  function isA(id, cid) {
    var e = element(id);
    return !!e && schema(e["class"]).lineage.indexOf(cid) >= 0;
  }
  function parentOf(id) {
    var i = id.lastIndexOf("/");
    return i <= 0 ? "/" : id.slice(0, i);
  }
  function child(id, feature) {
    var e = element(id);
    var ids = e && e.children[feature];
    return ids && ids.length ? ids[0] : null;
  }
  function name(id) {
    var e = element(id);
    return e ? (e.attrs.name !== undefined && e.attrs.name !== null && e.attrs.name !== "" ? e.attrs.name : e.label)
      : id;
  }
  function freshName(base) {
    var used = {};
    Object.keys(elements()).forEach(function (id) { used[element(id).attrs.name] = true; });
    for (var k = 1; ; k++) { if (!used[base + k]) { return base + k; } }
  }
  function problemsOf(id) {
    return S.problems.filter(function (p) { return p.id === id; }).map(function (p) { return p.text; });
  }
  // problems of an element or of anything it contains (a zone's vertex problem marks the zone)
  function problemsUnder(id) {
    var prefix = id === "/" ? "/" : id + "/";
    return S.problems.filter(function (p) { return p.id === id || (id !== "/" && p.id.indexOf(prefix) === 0); })
      .map(function (p) { return p.text; });
  }

  // -- edits ---------------------------------------------------------------------------------------------------
  function apply(state) {
    S.model = state.model;
    S.problems = state.problems;
    S.dirty = state.dirty;
    S.path = state.path;
    S.canUndo = state.canUndo;
    S.canRedo = state.canRedo;
    if (!element(S.selected)) { S.selected = "/"; }
    render();
    return state;
  }
  function failed(err) {
    status(err.message, true);
    if (err.data && err.data.problems && err.data.problems.length) {
      S.problems = err.data.problems;
      render();
    }
    throw err;
  }
  function edit(ops, select) {
    status("");
    return api("/api/edit", { ops: ops }).then(function (state) {
      if (select) { S.selected = typeof select === "function" ? select(state) : select; }
      return apply(state);
    }, failed);
  }
  function coordTree(lon, lat, alt) {
    return { "class": COORD, attrs: { longitude: lon, latitude: lat, altitude: alt } };
  }
  function polygonTree(latlngs, alt) {
    return { "class": "mml!Polygon", children: { vertices: latlngs.map(function (p) {
      return coordTree(p.lng, p.lat, alt);
    }) } };
  }
  function newId(state, parent, feature) {
    var e = state.model.elements[parent];
    var ids = e ? e.children[feature] : [];
    return ids && ids.length ? ids[ids.length - 1] : parent;
  }
  function defaultOf(cid, feature) {
    var f = schema(cid).features.filter(function (x) { return x.name === feature; })[0];
    return f && f.default !== null && f.default !== undefined ? Number(f.default) : null;
  }

  // -- the map -------------------------------------------------------------------------------------------------
  var map = L.map("map", { zoomControl: true, preferCanvas: false });
  map.setView([42.35, 13.4], 3);
  L.control.scale({ imperial: false }).addTo(map);
  var graticule = L.layerGroup().addTo(map);
  var modelLayer = L.featureGroup().addTo(map);
  var planLayer = L.featureGroup().addTo(map);
  var watchLayer = L.featureGroup().addTo(map);
  var layersById = {};
  var fitted = false;

  function drawGraticule() {
    graticule.clearLayers();
    var b = map.getBounds();
    var span = Math.max(b.getEast() - b.getWest(), b.getNorth() - b.getSouth());
    var steps = [1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 30];
    var step = steps.filter(function (s) { return span / s <= 12; })[0] || 30;
    var opts = { color: "#c8c8c0", weight: 1, interactive: false };
    for (var lon = Math.ceil(b.getWest() / step) * step; lon <= b.getEast(); lon += step) {
      graticule.addLayer(L.polyline([[b.getSouth(), lon], [b.getNorth(), lon]], opts));
    }
    for (var lat = Math.ceil(b.getSouth() / step) * step; lat <= b.getNorth(); lat += step) {
      graticule.addLayer(L.polyline([[lat, b.getWest()], [lat, b.getEast()]], opts));
    }
  }
  map.on("moveend", drawGraticule);
  if (map.pm) {
    map.pm.setGlobalOptions({ snappable: true, snapDistance: 15, allowSelfIntersection: true });
  }

  function latlngsOf(polygonId) {
    var e = element(polygonId);
    if (!e) { return []; }
    var feat = e.children.vertices ? "vertices" : "coordinates";
    return (e.children[feat] || []).map(function (cid) {
      var c = element(cid).attrs;
      return [c.latitude, c.longitude];
    });
  }
  function coordLatLng(cid) {
    var c = cid && element(cid) ? element(cid).attrs : null;
    return c && typeof c.latitude === "number" && typeof c.longitude === "number" ? [c.latitude, c.longitude] : null;
  }
  // the geometry an element is drawn with: [kind, holder id] (holder: the Polygon/Line/Coordinate element)
  function geometryOf(id) {
    if (isA(id, "mml!NoFlyZone")) { return ["polygon", child(id, "base")]; }
    if (isA(id, "mml!Obstacle")) { var v = child(id, "volume"); return ["polygon", v && child(v, "base")]; }
    if (isA(id, "mml!Drone")) { return ["point", child(id, "home")]; }
    if (isA(id, "mml!Task")) {
      var z = child(id, "zone");
      if (!z) { return null; }
      if (isA(z, "mml!Volume")) { return ["polygon", child(z, "base")]; }
      if (isA(z, "mml!Polygon")) { return ["polygon", z]; }
      if (isA(z, "mml!Line")) { return ["line", z]; }
      if (isA(z, "mml!Point")) { return ["point", child(z, "coordinate")]; }
    }
    return null;
  }
  function role(id) {
    if (isA(id, "mml!NoFlyZone")) { return "nofly"; }
    if (isA(id, "mml!Obstacle")) { return "obstacle"; }
    if (isA(id, "mml!Drone")) { return "drone"; }
    return "task";
  }
  var STYLE = { nofly: { color: "#d62728", fillColor: "#d62728", fillOpacity: 0.3 },
                obstacle: { color: "#333", fillColor: "#555", fillOpacity: 0.45 },
                task: { color: "#2ca02c", fillColor: "#2ca02c", fillOpacity: 0.15 },
                drone: { color: "#000", fillColor: "#2c6fbb", fillOpacity: 1 } };

  function tipFor(id, extra) {
    var box = el("span", null, "flyaq-tip");
    var e = element(id);
    box.appendChild(document.createTextNode(e.label + (extra ? "\n" + extra : "")));
    problemsUnder(id).forEach(function (p) { box.appendChild(document.createTextNode("\n\u26a0 " + p)); });
    return box;
  }
  function drawModel() {
    modelLayer.clearLayers();
    layersById = {};
    var all = [];
    Object.keys(elements()).forEach(function (id) {
      var g = geometryOf(id);
      if (!g || !g[1]) { return; }
      var r = role(id);
      var bad = problemsUnder(id).length > 0;
      var opts = L.Util.extend({ weight: 2, className: "flyaq-" + r + (bad ? " flyaq-error-shape" : "") +
                                 (id === S.selected ? " flyaq-selected" : "") }, STYLE[r]);
      if (id === S.selected) { opts.weight = 4; }
      var layer = null;
      if (g[0] === "polygon") {
        var ll = latlngsOf(g[1]);
        if (ll.length >= 3) { layer = L.polygon(ll, opts); }
        else if (ll.length) { layer = L.polyline(ll, opts); }
      } else if (g[0] === "line") {
        var line = latlngsOf(g[1]);
        if (line.length) { layer = L.polyline(line, L.Util.extend({}, opts, { weight: id === S.selected ? 9 : 6,
                                                                               opacity: 0.6 })); }
      } else {
        var p = coordLatLng(g[1]);
        if (p) { layer = L.circleMarker(p, L.Util.extend({}, opts, { radius: r === "drone" ? 7 : 9 })); }
      }
      if (!layer) { return; }
      layer.flyaqId = id;
      layer.flyaqHolder = g[1];
      layer.bindTooltip(tipFor(id), { sticky: true });
      layer.on("click", function (ev) {
        if (S.tool === "select") { L.DomEvent.stopPropagation(ev); select(id); }
      });
      modelLayer.addLayer(layer);
      layersById[id] = layer;
      all.push(layer);
    });
    // the view fits a mission when it is opened or imported into, never while it is being drawn
    if (!fitted) {
      fitted = true;
      if (all.length) { map.fitBounds(modelLayer.getBounds(), { padding: [30, 30], maxZoom: 18 }); }
    }
    var sel = layersById[S.selected];
    if (sel && S.tool === "select" && sel.pm && !(sel instanceof L.CircleMarker)) {
      sel.pm.enable({ snappable: true, allowSelfIntersection: true });
      sel.on("pm:edit pm:markerdragend pm:vertexadded pm:vertexremoved", function () { reshapeLater(sel); });
    } else if (sel && sel instanceof L.CircleMarker && S.tool === "select" && sel.pm) {
      sel.pm.enable({ snappable: true });
      sel.on("pm:dragend pm:edit", function () { reshapeLater(sel); });
    }
  }
  var reshapeTimer = null;
  function reshapeLater(layer) {
    clearTimeout(reshapeTimer);
    reshapeTimer = setTimeout(function () { reshape(layer); }, 150);
  }
  // a shape edited on the map: its holder's coordinates replaced (altitudes kept per vertex where they exist)
  function reshape(layer) {
    var holder = layer.flyaqHolder;
    var pts = layer.getLatLngs ? layer.getLatLngs() : [layer.getLatLng()];
    while (pts.length && Array.isArray(pts[0])) { pts = pts[0]; }
    setCoordinates(holder, pts.map(function (p) { return [p.lng, p.lat, null]; }));
  }
  // replace the coordinates of a holder (a Polygon/Line: its Coordinate list; a Coordinate: its values)
  function setCoordinates(holder, rows) {
    var h = element(holder);
    if (!h) { return Promise.resolve(); }
    if (h["class"] === COORD || schema(h["class"]).lineage.indexOf(COORD) >= 0) {
      var r = rows[0];
      var ops = [{ op: "set", id: holder, feature: "longitude", value: r[0] },
                 { op: "set", id: holder, feature: "latitude", value: r[1] }];
      if (r[2] !== null && r[2] !== undefined) { ops.push({ op: "set", id: holder, feature: "altitude", value: r[2] }); }
      return edit(ops);
    }
    var feat = coordFeature(h["class"]);
    var old = h.children[feat] || [];
    var alts = old.map(function (cid) { return element(cid).attrs.altitude; });
    var ops2 = rows.map(function (r, i) {
      var alt = r[2] !== null && r[2] !== undefined ? r[2] : (alts.length ? (i < alts.length ? alts[i] : alts[0]) : 0);
      return { op: "create", parent: holder, feature: feat, element: coordTree(r[0], r[1], alt) };
    });
    old.forEach(function (cid) { ops2.push({ op: "delete", id: cid }); });
    return edit(ops2);
  }
  function coordFeature(cid) {
    var f = schema(cid).features.filter(function (x) {
      return x.kind === "containment" && x.many && x.type === COORD;
    })[0];
    return f ? f.name : null;
  }

  // -- drawing new elements --------------------------------------------------------------------------------------
  function setTool(tool) {
    S.tool = tool;
    ["select", "drone", "task", "nofly", "obstacle"].forEach(function (t) {
      $("tool-" + t).classList.toggle("active", t === tool);
    });
    if (map.pm) { map.pm.disableDraw(); }
    if (tool === "select") { render(); return; }
    var shape = "Polygon";
    if (tool === "drone") { shape = "CircleMarker"; }
    if (tool === "task") {
      var k = $("task-shape").value;
      shape = k === "Line" ? "Line" : (k === "Point" ? "CircleMarker" : "Polygon");
    }
    drawModel();
    map.pm.enableDraw(shape, { snappable: true, snapDistance: 15, continueDrawing: false, finishOn: null });
  }
  function heightValue() {
    var h = Number($("height").value);
    return isFinite(h) && h > 0 ? h : 10;
  }
  function containerOps() {
    var ops = [];
    var root = element("/");
    if (!root.children.context || !root.children.context.length) {
      ops.push({ op: "create", parent: "/", feature: "context", element: { "class": "mml!Context" } });
    }
    if (!root.children.graph || !root.children.graph.length) {
      ops.push({ op: "create", parent: "/", feature: "graph", element: { "class": "mml!TaskDependencyGraph" } });
    }
    if (!root.children.swarm || !root.children.swarm.length) {
      ops.push({ op: "create", parent: "/", feature: "swarm", element: { "class": "mml!Swarm" } });
    }
    return ops;
  }
  function firstOf(cid) {
    return Object.keys(elements()).filter(function (id) { return isA(id, cid); })[0];
  }
  function created(layer) {
    var pts = layer.getLatLngs ? layer.getLatLngs() : [layer.getLatLng()];
    while (pts.length && Array.isArray(pts[0])) { pts = pts[0]; }
    map.removeLayer(layer);
    var tool = S.tool;
    var ops = containerOps();
    var parent, feature, tree, refs = null;
    if (tool === "drone") {
      parent = "/swarm"; feature = "drones";
      tree = { "class": "mml!Drone", attrs: { name: freshName("d") },
               children: { home: coordTree(pts[0].lng, pts[0].lat, 0.0) } };
      var model = firstOf("mml!DroneModel");
      if (model) { refs = { model: [model] }; }
    } else if (tool === "nofly") {
      parent = "/context"; feature = "noFlyZones";
      tree = { "class": "mml!NoFlyZone", attrs: { name: freshName("NF") }, children: { base: polygonTree(pts, 0.0) } };
    } else if (tool === "obstacle") {
      parent = "/context"; feature = "obstacles";
      tree = { "class": "mml!Obstacle", attrs: { name: freshName("obstacle") }, children: { volume: {
        "class": "mml!Volume", attrs: { height: heightValue() }, children: { base: polygonTree(pts, 0.0) } } } };
    } else if (tool === "task") {
      var cls = $("task-class").value;
      var shape = $("task-shape").value;
      var alt = defaultOf(cls, "altitude") || 0.0;
      var zone;
      if (shape === "Point") {
        zone = { "class": "mml!Point", children: { coordinate: coordTree(pts[0].lng, pts[0].lat, alt) } };
      } else if (shape === "Line") {
        zone = { "class": "mml!Line", children: { coordinates: pts.map(function (p) {
          return coordTree(p.lng, p.lat, alt);
        }) } };
      } else if (shape === "Volume") {
        zone = { "class": "mml!Volume", attrs: { height: heightValue() }, children: { base: polygonTree(pts, alt) } };
      } else {
        zone = polygonTree(pts, alt);
      }
      parent = "/graph"; feature = "tasks";
      tree = { "class": cls, attrs: { name: freshName(schema(cls).name) }, children: { zone: zone } };
    } else {
      return;
    }
    var op = { op: "create", parent: parent, feature: feature, element: tree };
    if (refs) { op.refs = refs; }
    ops.push(op);
    edit(ops, function (state) { return newId(state, parent, feature); }).then(function () { setTool("select"); },
                                                                                 function () { setTool("select"); });
  }
  map.on("pm:create", function (e) { created(e.layer); });

  // -- the containment tree --------------------------------------------------------------------------------------
  function select(id) {
    S.selected = id;
    render();
  }
  function renderTree() {
    var box = $("tree");
    clear(box);
    function node(id) {
      var e = element(id);
      var li = el("li");
      var label = el("span", e.attrs.name !== undefined && e.attrs.name !== null ? e.attrs.name : e.label);
      label.appendChild(el("span", schema(e["class"]).name, "cls"));
      label.dataset.id = id;
      if (id === S.selected) { label.classList.add("selected"); }
      if (problemsUnder(id).length) { label.classList.add("has-error"); }
      label.addEventListener("click", function () { select(id); });
      li.appendChild(label);
      var kids = [];
      Object.keys(e.children).forEach(function (f) {
        (e.children[f] || []).forEach(function (cid) {
          if (element(cid)["class"] !== COORD) { kids.push(cid); }
        });
      });
      if (kids.length) {
        var ul = el("ul");
        kids.forEach(function (cid) { ul.appendChild(node(cid)); });
        li.appendChild(ul);
      }
      return li;
    }
    var top = el("ul");
    top.appendChild(node("/"));
    box.appendChild(top);
  }

  // -- the properties form, from the class schema ----------------------------------------------------------------
  function parseValue(f, text) {
    if (f.enum) { return text; }
    if (f.python === "number" || f.python === "integer") {
      var n = Number(text);
      if (text.trim() === "" || !isFinite(n)) { throw new Error("'" + f.name + "' needs a number"); }
      return n;
    }
    return text;
  }
  function candidates(type) {
    return Object.keys(elements()).filter(function (id) { return isA(id, type); });
  }
  function row(labelText, field, doc) {
    var r = el("div", null, "row");
    var lab = el("label", labelText);
    if (doc) { lab.title = doc; }
    r.appendChild(lab);
    field.classList.add("field");
    r.appendChild(field);
    return r;
  }
  function attributeField(id, e, f) {
    var value = e.attrs[f.name];
    var isUnset = e.unset.indexOf(f.name) >= 0;
    var input;
    if (f.enum) {
      input = el("select");
      if (!f.many && f.lower === 0) { input.appendChild(el("option", "(default " + f.default + ")")).value = ""; }
      f.enum.forEach(function (lit) { var o = el("option", lit); o.value = lit; input.appendChild(o); });
      input.value = isUnset ? "" : value;
    } else if (f.python === "boolean" && !f.many) {
      input = el("input");
      input.type = "checkbox";
      input.checked = value === true;
    } else {
      input = el("input");
      input.type = "text";
      if (f.many) { input.value = (value || []).join(" "); input.placeholder = "values separated by spaces"; }
      else { input.value = isUnset || value === null || value === undefined ? "" : String(value); }
      if (!f.many && f.default !== null && f.default !== undefined) { input.placeholder = "default " + f.default; }
    }
    input.dataset.feature = f.name;
    input.addEventListener("change", function () {
      var v;
      try {
        if (input.type === "checkbox") { v = input.checked; }
        else if (f.many) {
          v = input.value.split(/[\s,]+/).filter(function (x) { return x; }).map(function (x) { return parseValue(f, x); });
        } else if (input.value === "") { v = null; }
        else { v = parseValue(f, input.value); }
      } catch (err) { input.classList.add("bad"); status(err.message, true); return; }
      edit([{ op: "set", id: id, feature: f.name, value: v }]).catch(function () { input.classList.add("bad"); });
    });
    return input;
  }
  function referenceField(id, e, f) {
    var current = e.refs[f.name] || [];
    var options = candidates(f.type);
    if (f.many) {
      var box = el("div");
      box.dataset.feature = f.name;
      options.forEach(function (cid) {
        var lab = el("label");
        var cb = el("input");
        cb.type = "checkbox";
        cb.value = cid;
        cb.checked = current.indexOf(cid) >= 0;
        cb.addEventListener("change", function () {
          var chosen = Array.prototype.slice.call(box.querySelectorAll("input:checked")).map(function (c) { return c.value; });
          edit([{ op: "ref", id: id, feature: f.name, targets: chosen }]);
        });
        lab.appendChild(cb);
        lab.appendChild(document.createTextNode(name(cid) + " "));
        box.appendChild(lab);
      });
      if (!options.length) { box.appendChild(el("span", "(none to choose)", "doc")); }
      return box;
    }
    var sel = el("select");
    sel.dataset.feature = f.name;
    var none = el("option", "(none)");
    none.value = "";
    sel.appendChild(none);
    options.forEach(function (cid) { var o = el("option", name(cid)); o.value = cid; sel.appendChild(o); });
    sel.value = current[0] || "";
    sel.addEventListener("change", function () {
      edit([{ op: "ref", id: id, feature: f.name, targets: sel.value ? [sel.value] : [] }]);
    });
    return sel;
  }
  function containmentField(id, e, f) {
    var box = el("div");
    box.dataset.feature = f.name;
    var kids = e.children[f.name] || [];
    if (f.type === COORD && f.many) {
      box.appendChild(coordinatesEditor(id));
      return box;
    }
    kids.forEach(function (cid) {
      var line = el("div");
      var link = el("span", element(cid).label, "link");
      link.addEventListener("click", function () { select(cid); });
      line.appendChild(link);
      box.appendChild(line);
    });
    if (f.many || !kids.length) {
      var classes = f.classes.filter(function (c) { return !schema(c).abstract; });
      var sel = el("select");
      sel.dataset.add = f.name;
      classes.forEach(function (c) { var o = el("option", schema(c).name); o.value = c; sel.appendChild(o); });
      var add = el("button", "Add");
      add.type = "button";
      add.dataset.add = f.name;
      add.addEventListener("click", function () {
        var cls = sel.value;
        var tree = { "class": cls, attrs: {} };
        if (schema(cls).features.some(function (x) { return x.name === "name"; })) {
          tree.attrs.name = freshName(schema(cls).name);
        }
        edit([{ op: "create", parent: id, feature: f.name, element: tree }],
             function (state) { return newId(state, id, f.name); });
      });
      var line2 = el("div");
      line2.appendChild(sel);
      line2.appendChild(add);
      box.appendChild(line2);
    }
    return box;
  }
  // the coordinates of an element's geometry as "lon lat alt" lines, typed or pasted
  function coordinatesEditor(holder) {
    var box = el("div");
    var h = element(holder);
    var area = el("textarea");
    area.id = "coords";
    var rows;
    if (h["class"] === COORD) { rows = [holder]; } else { rows = h.children[coordFeature(h["class"])] || []; }
    area.rows = Math.min(8, Math.max(2, rows.length + 1));
    area.value = rows.map(function (cid) {
      var a = element(cid).attrs;
      return [a.longitude, a.latitude, a.altitude === undefined ? 0 : a.altitude].join(" ");
    }).join("\n");
    area.placeholder = "longitude latitude altitude, one point a line";
    var btn = el("button", "Apply coordinates");
    btn.type = "button";
    btn.id = "apply-coords";
    btn.addEventListener("click", function () {
      var parsed = [];
      var bad = null;
      area.value.split("\n").forEach(function (line, i) {
        var parts = line.trim().split(/[\s,;]+/).filter(function (x) { return x; });
        if (!parts.length) { return; }
        var nums = parts.map(Number);
        if (nums.length < 2 || nums.length > 3 || nums.some(function (n) { return !isFinite(n); })) {
          bad = "line " + (i + 1) + ": expected longitude latitude [altitude]";
        }
        parsed.push([nums[0], nums[1], nums.length > 2 ? nums[2] : null]);
      });
      if (bad || !parsed.length) { status(bad || "no coordinates", true); return; }
      setCoordinates(holder, parsed);
    });
    box.appendChild(area);
    box.appendChild(btn);
    return box;
  }
  function renderProps() {
    var box = $("props");
    clear(box);
    var id = S.selected;
    var e = element(id);
    if (!e) { return; }
    var sc = schema(e["class"]);
    box.appendChild(el("div", e.label, "title"));
    if (sc.doc) { box.appendChild(el("div", sc.doc, "doc")); }
    problemsOf(id).forEach(function (p) { box.appendChild(el("div", p, "errors")); });
    var g = geometryOf(id);
    if (g && g[1]) { box.appendChild(row("coordinates", coordinatesEditor(g[1]))); }
    sc.features.forEach(function (f) {
      var field;
      if (f.kind === "attribute") { field = attributeField(id, e, f); }
      else if (f.kind === "reference") { field = referenceField(id, e, f); }
      else { field = containmentField(id, e, f); }
      box.appendChild(row(f.name + (f.lower > 0 ? " *" : ""), field, f.doc));
    });
    if (id !== "/") {
      var del = el("button", "Delete " + sc.name);
      del.type = "button";
      del.id = "delete";
      del.addEventListener("click", function () { S.selected = parentOf(id); edit([{ op: "delete", id: id }]); });
      box.appendChild(del);
      var up = el("span", "select container", "link");
      up.addEventListener("click", function () { select(parentOf(id)); });
      box.appendChild(document.createTextNode(" "));
      box.appendChild(up);
    }
  }
  function renderProblems() {
    var box = $("problems");
    clear(box);
    $("problem-count").textContent = S.problems.length ? "(" + S.problems.length + ")" : "(none)";
    S.problems.forEach(function (p) {
      var li = el("li", p.text);
      li.dataset.id = p.id;
      li.addEventListener("click", function () { select(p.id); });
      box.appendChild(li);
    });
  }

  // -- the dependency graph (SVG) --------------------------------------------------------------------------------
  var SVG = "http://www.w3.org/2000/svg";
  function svg(tag, attrs) {
    var e = document.createElementNS(SVG, tag);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    return e;
  }
  function graphEdges() {
    var out = [];
    var g = child("/", "graph");
    if (!g) { return out; }
    (element(g).children.dependencies || []).forEach(function (d) {
      var de = element(d);
      var srcs = de.refs.sources || de.refs.source || [];
      var tgts = de.refs.targets || de.refs.target || [];
      srcs.forEach(function (s) { tgts.forEach(function (t) { out.push([s, t, d]); }); });
    });
    return out;
  }
  function renderGraph() {
    var tools = $("graph-tools");
    clear(tools);
    var g = child("/", "graph");
    var box = $("graph");
    clear(box);
    if (!g) { return; }
    var sel = el("select");
    sel.id = "node-class";
    Object.keys(S.classes).filter(function (c) {
      return !S.classes[c].abstract && S.classes[c].lineage.indexOf("mml!TaskNode") >= 0;
    }).forEach(function (c) { var o = el("option", S.classes[c].name); o.value = c; sel.appendChild(o); });
    var add = el("button", "Add task node");
    add.type = "button";
    add.id = "add-node";
    add.addEventListener("click", function () {
      edit([{ op: "create", parent: g, feature: "tasks", element: { "class": sel.value,
             attrs: { name: freshName(S.classes[sel.value].name) } } }],
           function (state) { return newId(state, g, "tasks"); });
    });
    tools.appendChild(sel);
    tools.appendChild(add);
    tools.appendChild(el("span", " drag from one task to another to order them; click an arrow to remove it", "doc"));
    var tasks = element(g).children.tasks || [];
    var edges = graphEdges();
    // layers: the longest path from a task without predecessor (bounded: a cycle does not loop)
    var level = {};
    tasks.forEach(function (t) { level[t] = 0; });
    for (var pass = 0; pass < tasks.length; pass++) {
      edges.forEach(function (e) {
        if (level[e[0]] !== undefined && level[e[1]] !== undefined && level[e[1]] < level[e[0]] + 1) {
          level[e[1]] = Math.min(level[e[0]] + 1, tasks.length);
        }
      });
    }
    var rows = {};
    var pos = {};
    var W = 110, H = 26, GX = 40, GY = 14;
    tasks.forEach(function (t) {
      var l = level[t];
      rows[l] = (rows[l] || 0) + 1;
      pos[t] = { x: 8 + l * (W + GX), y: 8 + (rows[l] - 1) * (H + GY) };
    });
    var width = 16 + (Math.max.apply(null, [0].concat(tasks.map(function (t) { return level[t]; }))) + 1) * (W + GX);
    var height = 16 + Math.max.apply(null, [1].concat(Object.keys(rows).map(function (k) { return rows[k]; }))) * (H + GY);
    var root = svg("svg", { viewBox: "0 0 " + width + " " + height, height: String(height) });
    root.id = "graph-svg";
    var defs = svg("defs");
    var marker = svg("marker", { id: "arrow", viewBox: "0 0 10 10", refX: "10", refY: "5", markerWidth: "7",
                                 markerHeight: "7", orient: "auto-start-reverse" });
    marker.appendChild(svg("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#555" }));
    defs.appendChild(marker);
    root.appendChild(defs);
    edges.forEach(function (e) {
      var a = pos[e[0]], b = pos[e[1]];
      if (!a || !b) { return; }
      var line = svg("line", { x1: a.x + W, y1: a.y + H / 2, x2: b.x, y2: b.y + H / 2, "class": "edge",
                               "marker-end": "url(#arrow)" });
      line.dataset.source = e[0];
      line.dataset.target = e[1];
      var title = svg("title");
      title.textContent = name(e[0]) + " \u2192 " + name(e[1]) + " (" + schema(element(e[2])["class"]).name + ")";
      line.appendChild(title);
      line.addEventListener("click", function () {
        edit([{ op: "edge", action: "remove", source: e[0], target: e[1] }]);
      });
      root.appendChild(line);
    });
    var drag = null;
    var dragLine = svg("line", { "class": "drag" });
    function point(ev) {
      var r = root.getBoundingClientRect();
      return { x: (ev.clientX - r.left) * width / r.width, y: (ev.clientY - r.top) * height / r.height };
    }
    tasks.forEach(function (t) {
      var p = pos[t];
      var gnode = svg("g", { transform: "translate(" + p.x + "," + p.y + ")" });
      gnode.setAttribute("class", "node" + (problemsUnder(t).length ? " error" : "") + (t === S.selected ? " selected" : ""));
      gnode.dataset.id = t;
      gnode.appendChild(svg("rect", { width: String(W), height: String(H), rx: "4" }));
      var label = svg("text", { x: "6", y: "17" });
      var n = String(name(t));
      label.textContent = n.length > 16 ? n.slice(0, 15) + "\u2026" : n;
      gnode.appendChild(label);
      var title = svg("title");
      title.textContent = element(t).label + problemsUnder(t).map(function (x) { return "\n\u26a0 " + x; }).join("");
      gnode.appendChild(title);
      gnode.addEventListener("mousedown", function (ev) {
        ev.preventDefault();
        drag = { from: t };
        var q = point(ev);
        dragLine.setAttribute("x1", p.x + W);
        dragLine.setAttribute("y1", p.y + H / 2);
        dragLine.setAttribute("x2", q.x);
        dragLine.setAttribute("y2", q.y);
        root.appendChild(dragLine);
      });
      gnode.addEventListener("mouseup", function () {
        if (!drag) { return; }
        var from = drag.from;
        drag = null;
        if (dragLine.parentNode) { root.removeChild(dragLine); }
        if (from === t) { select(t); return; }
        edit([{ op: "edge", action: "add", source: from, target: t }]);
      });
      root.appendChild(gnode);
    });
    root.addEventListener("mousemove", function (ev) {
      if (!drag) { return; }
      var q = point(ev);
      dragLine.setAttribute("x2", q.x);
      dragLine.setAttribute("y2", q.y);
    });
    root.addEventListener("mouseleave", function () {
      drag = null;
      if (dragLine.parentNode) { root.removeChild(dragLine); }
    });
    box.appendChild(root);
  }

  // -- header ----------------------------------------------------------------------------------------------------
  function renderHeader() {
    $("file").textContent = (S.path || "") + (S.dirty ? " \u25cf" : "");
    $("undo").disabled = !S.canUndo;
    $("redo").disabled = !S.canRedo;
    document.title = (S.path || "") + " \u00b7 flyaq studio";
  }
  function render() {
    renderHeader();
    renderTree();
    renderProps();
    renderProblems();
    renderGraph();
    drawModel();
  }

  // -- dialogs (in the page: a model string is never a prompt's or confirm's text source of truth) ---------------
  function dialog(message, buttons, withText) {
    return new Promise(function (resolve) {
      var box = $("dialog-box");
      clear(box);
      box.appendChild(el("div", message));
      var area = null;
      if (withText !== undefined) {
        area = el(withText === "line" ? "input" : "textarea");
        area.id = "dialog-text";
        if (withText === "line") { area.type = "text"; area.size = 40; }
        box.appendChild(area);
      }
      var bar = el("div", null, "buttons");
      buttons.forEach(function (b) {
        var btn = el("button", b[0]);
        btn.type = "button";
        btn.dataset.choice = b[1];
        btn.addEventListener("click", function () {
          $("dialog").hidden = true;
          resolve({ choice: b[1], text: area ? area.value : null });
        });
        bar.appendChild(btn);
      });
      box.appendChild(bar);
      $("dialog").hidden = false;
      if (area) { area.focus(); }
    });
  }

  // -- files -----------------------------------------------------------------------------------------------------
  function loadFiles() {
    return api("/api/files").then(function (j) {
      var sel = $("files");
      clear(sel);
      j.files.forEach(function (f) { var o = el("option", f); o.value = f; sel.appendChild(o); });
      if (S.path) { sel.value = S.path; }
    });
  }
  function save(confirmed) {
    return api("/api/save", { confirm: !!confirmed }).then(function (state) {
      apply(state);
      status("saved " + state.path);
      loadFiles();
    }, function (err) {
      if (err.status === 409) {
        return dialog("The mission has " + S.problems.length + " problem(s). Save it anyway?",
                      [["Save anyway", "yes"], ["Cancel", "no"]]).then(function (r) {
          if (r.choice === "yes") { return save(true); }
          status("not saved");
        });
      }
      status(err.message, true);
    });
  }
  function guardUnsaved() {
    if (!S.dirty) { return Promise.resolve(true); }
    return dialog("The mission has unsaved changes. Discard them?", [["Discard", "yes"], ["Cancel", "no"]])
      .then(function (r) { return r.choice === "yes"; });
  }
  $("open").addEventListener("click", function () {
    guardUnsaved().then(function (ok) {
      if (!ok) { return; }
      api("/api/open", { path: $("files").value }).then(function (state) {
        fitted = false; S.selected = "/"; clearPlan(); apply(state); status("opened " + state.path);
      }, failed);
    });
  });
  $("new").addEventListener("click", function () {
    guardUnsaved().then(function (ok) {
      if (!ok) { return; }
      dialog("File name of the new mission (in the studio's folder):", [["Create", "yes"], ["Cancel", "no"]], "line")
        .then(function (r) {
          if (r.choice !== "yes") { return; }
          api("/api/new", { path: r.text }).then(function (state) {
            fitted = false; S.selected = "/"; clearPlan(); apply(state);
          }, failed);
        });
    });
  });
  $("save").addEventListener("click", function () { save(false); });
  function undo() { api("/api/undo", {}).then(apply, failed); }
  function redo() { api("/api/redo", {}).then(apply, failed); }
  $("undo").addEventListener("click", undo);
  $("redo").addEventListener("click", redo);
  document.addEventListener("keydown", function (ev) {
    var t = ev.target && ev.target.tagName;
    if (t === "INPUT" || t === "TEXTAREA" || t === "SELECT") { return; }
    if ((ev.ctrlKey || ev.metaKey) && ev.key.toLowerCase() === "z") { ev.preventDefault(); if (ev.shiftKey) { redo(); } else { undo(); } }
    else if ((ev.ctrlKey || ev.metaKey) && ev.key.toLowerCase() === "y") { ev.preventDefault(); redo(); }
    else if (ev.key === "Escape") { setTool("select"); }
  });
  ["select", "drone", "task", "nofly", "obstacle"].forEach(function (t) {
    $("tool-" + t).addEventListener("click", function () { setTool(t); });
  });
  $("import").addEventListener("click", function () {
    dialog("Paste a GeoJSON or KML document; import its areas as (task zones of the class chosen in the toolbar, " +
           "no-fly zones or obstacles of the height in the toolbar):",
           [["As task zones", "task"], ["As no-fly zones", "nofly"], ["As obstacles", "obstacle"], ["Cancel", ""]], "area")
      .then(function (r) {
        if (!r.choice || !r.text) { return; }
        var fmt = r.text.trim().charAt(0) === "<" ? "kml" : "geojson";
        api("/api/import", { format: fmt, text: r.text, role: r.choice, taskClass: $("task-class").value,
                             height: heightValue() }).then(function (state) {
          fitted = false; apply(state); status("imported " + state.imported + " area(s)");
        }, failed);
      });
  });

  // -- plan --------------------------------------------------------------------------------------------------------
  function clearPlan() {
    planLayer.clearLayers();
    S.plan = null;
    $("plan-panel").hidden = true;
  }
  function nearest(run, latlng) {
    var best = 0, bd = Infinity;
    run.latlngs.forEach(function (p, i) {
      var d = map.distance(latlng, p);
      if (d < bd) { bd = d; best = i; }
    });
    return best;
  }
  function timeAt(drone, run, i) {
    var p = run.latlngs[i], alt = run.alts[i];
    var best = null, bd = Infinity;
    drone.timed.forEach(function (q) {
      if (q[3] < run.start - 1e-6 || q[3] > run.end + 1e-6) { return; }
      var d = Math.abs(q[0] - p[0]) + Math.abs(q[1] - p[1]) + Math.abs(q[2] - alt) * 1e-5;
      if (d < bd) { bd = d; best = q[3]; }
    });
    return best;
  }
  function drawPlan(plan) {
    planLayer.clearLayers();
    plan.enlarged.forEach(function (z) {
      planLayer.addLayer(L.polygon(z.latlngs, { color: z.kind === "no-fly" ? "#d62728" : "#333", weight: 1,
        dashArray: "4 4", fill: false, interactive: false, className: "flyaq-enlarged" }));
    });
    plan.drones.forEach(function (d, k) {
      var group = L.featureGroup();
      d.runs.forEach(function (run) {
        var tip = el("span", "", "flyaq-tip");
        var line = L.polyline(run.latlngs, { color: d.colour, weight: run.phase === "task" ? 3 : 2.5, opacity: 0.9,
          dashArray: run.phase === "task" ? null : "6 5", className: "flyaq-plan-path flyaq-plan-drone-" + k });
        line.bindTooltip(tip, { sticky: true });
        line.on("mousemove", function (ev) {
          var i = nearest(run, ev.latlng);
          var t = timeAt(d, run, i);
          tip.textContent = "drone " + d.name + " \u00b7 " + (run.task ? "task " + run.task : "mission") + " \u00b7 " +
            run.phase + "\naltitude " + run.alts[i].toFixed(1) + " m \u00b7 t " + (t === null ? "?" : t.toFixed(0)) + " s";
        });
        group.addLayer(line);
      });
      d.photos.forEach(function (p) {
        var c = L.circleMarker(p.latlng, { radius: 2.5, color: d.colour, weight: 1, fillColor: "#fff", fillOpacity: 1,
                                           className: "flyaq-plan-photo flyaq-plan-drone-" + k });
        c.bindTooltip(el("span", p.action + " \u00b7 drone " + d.name + " \u00b7 task " + p.task + " \u00b7 " +
                         p.alt.toFixed(0) + " m \u00b7 t " + p.t.toFixed(0) + " s", "flyaq-tip"));
        group.addLayer(c);
      });
      d.layer = group;
      if (!S.hidden[d.name]) { planLayer.addLayer(group); }
    });
  }
  function renderPlan(plan) {
    var box = $("plan-info");
    clear(box);
    $("plan-panel").hidden = false;
    var verdict = el("div", (plan.check.safe ? "plan is safe: " : "plan is NOT safe: ") + plan.check.summary,
                     plan.check.safe ? "verdict-safe" : "verdict-unsafe");
    verdict.id = "verdict";
    box.appendChild(verdict);
    plan.check.violations.forEach(function (v) { box.appendChild(el("div", v, "errors")); });
    box.appendChild(el("div", "plan folder " + plan.folder + " \u00b7 makespan " + plan.makespan + " s", "doc"));
    var toggles = el("div");
    toggles.id = "plan-toggles";
    plan.drones.forEach(function (d) {
      var lab = el("label");
      var cb = el("input");
      cb.type = "checkbox";
      cb.checked = !S.hidden[d.name];
      cb.dataset.drone = d.name;
      cb.addEventListener("change", function () {
        S.hidden[d.name] = !cb.checked;
        if (cb.checked) { planLayer.addLayer(d.layer); } else { planLayer.removeLayer(d.layer); }
      });
      var swatch = el("span", "\u25a0 ");
      swatch.style.color = d.colour;
      lab.appendChild(cb);
      lab.appendChild(swatch);
      lab.appendChild(document.createTextNode(d.name + " "));
      toggles.appendChild(lab);
    });
    box.appendChild(toggles);
    var table = el("table");
    table.id = "plan-table";
    var head = el("tr");
    ["drone", "states", "movements", "actions", "distance (m)", "est. time (s)", "tasks"].forEach(function (h) {
      head.appendChild(el("th", h));
    });
    table.appendChild(head);
    plan.table.forEach(function (r) {
      var tr = el("tr");
      [r.drone, r.states, r.movements, r.actions, r.distance, r.time, r.tasks.join(", ")].forEach(function (v) {
        tr.appendChild(el("td", v));
      });
      table.appendChild(tr);
    });
    box.appendChild(table);
    var img = el("img");
    img.id = "timeline";
    img.alt = "timeline of the plan";
    img.src = "/api/plan/timeline.png?plan=" + encodeURIComponent(plan.digest || "");
    box.appendChild(img);
  }
  $("plan").addEventListener("click", function () {
    status("planning\u2026");
    api("/api/plan", {}).then(function (plan) {
      S.plan = plan;
      drawPlan(plan);
      renderPlan(plan);
      status("planned into " + plan.folder);
      window.flyaqStudio.planShown = Date.now();
    }, function (err) {
      clearPlan();
      status("plan failed: " + err.message, true);
      if (err.data && err.data.problems && err.data.problems.length) { S.problems = err.data.problems; render(); }
      else { markNamed(err.message); }
    });
  });
  // a planner error names elements in quotes: mark those (map and panel)
  function markNamed(message) {
    var named = [];
    var re = /'([^']+)'/g, m;
    while ((m = re.exec(message)) !== null) { named.push(m[1]); }
    var ids = Object.keys(elements()).filter(function (id) { return named.indexOf(element(id).attrs.name) >= 0; });
    if (!ids.length) { ids = ["/"]; }
    S.problems = S.problems.concat(ids.map(function (id) { return { id: id, text: "plan: " + message }; }));
    render();
  }

  // -- watch: replay of telemetry.csv ----------------------------------------------------------------------------
  var playing = null;
  function sampleAt(track, t) {
    var ts = track.t, lo = 0, hi = ts.length - 1;
    if (t <= ts[0]) { return 0; }
    if (t >= ts[hi]) { return hi; }
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (ts[mid] <= t) { lo = mid; } else { hi = mid; } }
    return lo;
  }
  function showAt(t) {
    var f = S.flight;
    var lines = [];
    Object.keys(f.drones).forEach(function (n) {
      var tr = f.drones[n];
      var i = sampleAt(tr, t);
      var j = Math.min(i + 1, tr.t.length - 1);
      var a = tr.t[j] > tr.t[i] ? Math.max(0, Math.min(1, (t - tr.t[i]) / (tr.t[j] - tr.t[i]))) : 0;
      var lat = tr.latlngs[i][0] + a * (tr.latlngs[j][0] - tr.latlngs[i][0]);
      var lng = tr.latlngs[i][1] + a * (tr.latlngs[j][1] - tr.latlngs[i][1]);
      var alt = tr.alts[i] + a * (tr.alts[j] - tr.alts[i]);
      tr.marker.setLatLng([lat, lng]);
      var text = n + " \u00b7 " + tr.modes[i] + " \u00b7 " + alt.toFixed(1) + " m" +
        (tr.battery[i] === null ? "" : " \u00b7 battery " + tr.battery[i] + " %");
      tr.tip.textContent = text;
      lines.push(text);
    });
    $("watch-time").textContent = "t = " + t.toFixed(1) + " s";
    var st = $("watch-state");
    clear(st);
    lines.forEach(function (l) { st.appendChild(el("div", l)); });
    var ev = $("watch-events");
    clear(ev);
    f.events.filter(function (e) { return e.t <= t; }).slice(-6).forEach(function (e) {
      ev.appendChild(el("div", e.t.toFixed(1) + " s \u00b7 " + e.drone + " \u00b7 " + e.kind + " \u00b7 " + e.detail));
    });
  }
  function startWatch(flight) {
    S.flight = flight;
    watchLayer.clearLayers();
    var t0 = Infinity, t1 = -Infinity;
    Object.keys(flight.drones).forEach(function (n, k) {
      var tr = flight.drones[n];
      t0 = Math.min(t0, tr.t[0]);
      t1 = Math.max(t1, tr.t[tr.t.length - 1]);
      watchLayer.addLayer(L.polyline(tr.latlngs, { color: "#000", weight: 1.5, opacity: 0.6, dashArray: "1 4",
                                                   className: "flyaq-flown", interactive: false }));
      tr.tip = el("span", n, "flyaq-tip");
      tr.marker = L.circleMarker(tr.latlngs[0], { radius: 6, color: "#000", weight: 2, fillColor: "#ffd400",
                                                  fillOpacity: 1, className: "flyaq-watch-drone flyaq-watch-" + k });
      tr.marker.bindTooltip(tr.tip, { permanent: true, direction: "right", offset: [8, 0] });
      watchLayer.addLayer(tr.marker);
    });
    var box = $("watch-info");
    clear(box);
    $("watch-panel").hidden = false;
    var slider = el("input");
    slider.type = "range";
    slider.id = "watch-slider";
    slider.min = String(t0);
    slider.max = String(t1);
    slider.step = "any";
    slider.value = String(t0);
    var play = el("button", "Play");
    play.type = "button";
    play.id = "watch-play";
    var speed = el("select");
    speed.id = "watch-speed";
    [1, 5, 10, 30, 100].forEach(function (s) { var o = el("option", s + "\u00d7"); o.value = String(s); speed.appendChild(o); });
    speed.value = "10";
    box.appendChild(slider);
    box.appendChild(play);
    box.appendChild(speed);
    box.appendChild(el("div", "", "doc")).id = "watch-time";
    box.appendChild(el("div")).id = "watch-state";
    box.appendChild(el("div", "", "doc")).id = "watch-events";
    slider.addEventListener("input", function () { showAt(Number(slider.value)); });
    play.addEventListener("click", function () {
      if (playing) { clearInterval(playing); playing = null; play.textContent = "Play"; return; }
      play.textContent = "Pause";
      var last = Date.now();
      playing = setInterval(function () {
        var now = Date.now();
        var t = Number(slider.value) + (now - last) / 1000 * Number(speed.value);
        last = now;
        if (t >= t1) { t = t1; clearInterval(playing); playing = null; play.textContent = "Play"; }
        slider.value = String(t);
        showAt(t);
      }, 100);
    });
    showAt(t0);
  }
  $("watch").addEventListener("click", function () {
    $("watch-panel").hidden = false;  // the Live toggle is there even before anything was flown
    api("/api/flight").then(function (f) { startWatch(f); status("flight loaded"); }, function (err) {
      status(err.message, true);
    });
  });

  // -- watch: live view of a running flyaq simulate (server-sent events from /api/live) -----------------------------
  var live = { source: null, layer: L.featureGroup().addTo(map), drones: {} };
  var MAX_LIVE_EVENTS = 200;
  function liveText(p) {
    return p.drone + " \u00b7 " + p.mode + " \u00b7 " + (p.alt === null ? "?" : p.alt.toFixed(1)) + " m" +
      (p.battery === null ? "" : " \u00b7 battery " + p.battery + " %") +
      " \u00b7 t " + (p.t === null ? "?" : p.t.toFixed(1)) + " s";
  }
  function livePosition(p) {
    if (p.latlng[0] === null || p.latlng[1] === null) { return; }
    var d = live.drones[p.drone];
    if (!d) {
      var k = Object.keys(live.drones).length;
      // first and away (the farthest it went from there, in degrees) let a test see the marker travel
      d = live.drones[p.drone] = { tip: el("span", p.drone, "flyaq-tip"), line: el("div"), moves: 0,
                                   first: p.latlng, away: 0 };
      d.marker = L.circleMarker(p.latlng, { radius: 6, color: "#000", weight: 2, fillColor: "#00c8ff", fillOpacity: 1,
                                            className: "flyaq-live-drone flyaq-live-" + k });
      d.marker.bindTooltip(d.tip, { permanent: true, direction: "right", offset: [8, 0] });
      live.layer.addLayer(d.marker);
      $("live-state").appendChild(d.line);
    }
    d.marker.setLatLng(p.latlng);
    d.moves += 1;
    d.away = Math.max(d.away, Math.abs(p.latlng[0] - d.first[0]) + Math.abs(p.latlng[1] - d.first[1]));
    d.tip.textContent = d.line.textContent = liveText(p);
  }
  function liveEvent(e) {
    var list = $("live-events");
    list.appendChild(el("li", (e.t === null ? "?" : e.t.toFixed(1)) + " s \u00b7 " + e.drone + " \u00b7 " + e.kind +
                              " \u00b7 " + e.detail));
    while (list.childNodes.length > MAX_LIVE_EVENTS) { list.removeChild(list.firstChild); }
    list.scrollTop = list.scrollHeight;
  }
  function stopLive(text, isError) {
    if (live.source) { live.source.close(); live.source = null; }
    $("live").classList.remove("active");
    $("live").textContent = "Live";
    $("live-status").textContent = text || "";
    if (isError) { status(text, true); }
  }
  function data(m) { return JSON.parse(m.data); }
  $("live").addEventListener("click", function () {
    if (live.source) { stopLive("stopped"); return; }
    live.layer.clearLayers();
    live.drones = {};
    clear($("live-state"));
    clear($("live-events"));
    var src = live.source = new EventSource("/api/live");
    $("live").classList.add("active");
    $("live").textContent = "Stop live";
    $("live-status").textContent = "waiting for flyaq simulate\u2026";
    src.addEventListener("position", function (m) { $("live-status").textContent = "flying"; livePosition(data(m)); });
    src.addEventListener("flight", function (m) { liveEvent(data(m)); });
    src.addEventListener("end", function (m) { stopLive(data(m).reason); });
    src.addEventListener("refused", function (m) { stopLive(data(m), true); });
    src.onerror = function () {  // a refusal (no plan) or a lost server: no blind reconnection
      if (live.source === src) { stopLive("live view unavailable (press Plan first, or the studio stopped)", true); }
    };
  });

  // -- start -----------------------------------------------------------------------------------------------------
  window.flyaqStudio = { map: map, S: S, live: live, select: select, setTool: setTool, ready: false, planShown: null };
  Promise.all([api("/api/classes"), api("/api/config"), api("/api/state")]).then(function (r) {
    S.classes = r[0];
    if (r[1].tiles) { L.tileLayer(r[1].tiles, { maxZoom: 20 }).addTo(map); }
    var sel = $("task-class");
    Object.keys(S.classes).filter(function (c) {
      return !S.classes[c].abstract && S.classes[c].lineage.indexOf("mml!Task") >= 0;
    }).forEach(function (c) { var o = el("option", S.classes[c].name); o.value = c; sel.appendChild(o); });
    apply(r[2]);
    drawGraticule();
    window.flyaqStudio.ready = true;
    return loadFiles();
  }).catch(function (err) { status(err.message, true); });
})();
