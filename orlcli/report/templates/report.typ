// The PDF report, typeset by Typst. The report arrives as JSON in sys.inputs.report
// (written by orlcli.report.pdf); every string in it is data, shown as text, except the
// package's own prose, which pandoc turned into Typst markup ("markup" fields).
#let data = json(bytes(sys.inputs.report))
#let accent = rgb("#1f5fa8")
#let muted = rgb("#5b6672")
#let rule = rgb("#d6dbe1")
#let tint = rgb("#f4f6f8")
#let warn = rgb("#9c2a00")

#set document(title: data.title, author: "orl report")
#set page(
  // The text width is the width the figures are drawn for (TEXT_WIDTH_IN in pdf.py).
  width: 210mm,
  height: 297mm,
  margin: (x: (210mm - data.text_width_in * 1in) / 2, top: 22mm, bottom: 24mm),
  footer: context {
    set text(size: 8pt, fill: muted)
    let (here, last) = (counter(page).get().first(), counter(page).final().first())
    grid(columns: (1fr, auto), data.title, [page #here of #last])
  },
)
#set text(font: "Libertinus Serif", size: 10.5pt, lang: "en")
#set par(justify: true, leading: 0.6em, spacing: 0.9em)
#show raw: set text(font: "DejaVu Sans Mono", size: 8pt)
#set heading(numbering: "1.1")
#show heading: set text(fill: rgb("#1d232b"))
#show heading.where(level: 1): it => {
  set text(size: 16pt)
  block(above: 0.5em, below: 1em, it)
}
#show heading.where(level: 2): set text(size: 13pt)
#show heading.where(level: 3): set text(size: 11.5pt)
#show figure: set block(breakable: true)
#show figure.caption: set text(size: 9pt, fill: muted)
#show figure.where(kind: table): set figure.caption(position: top)
#show link: set text(fill: accent)

#let notice(body) = block(
  width: 100%, inset: 8pt, stroke: (left: 3pt + warn), fill: rgb("#fff4ef"),
  text(fill: warn, weight: "bold", body),
)

// A command line breaks only between its words, never inside an argument.
#let command-text(line) = line.split(" ").map(word => box(raw(word))).join(" ")

#let source-note(source) = text(size: 8pt, fill: muted, "(" + source + ")")

#let show-table(b) = {
  let n = b.header.len()
  let align-of(i) = if b.numeric.at(i) { right } else { left }
  // A short table stays on one page; a long one breaks, its header repeated.
  show figure: set block(breakable: b.rows.len() > 12)
  figure(
    kind: table,
    caption: [#b.caption #source-note(b.source)],
    {
      set text(size: if n > 7 { 7.5pt } else { 8.5pt })
      set par(justify: false)
      table(
        columns: n,
        stroke: (x, y) => (bottom: if y == 0 { 1pt + rule } else { 0.5pt + rule }),
        fill: (x, y) => if y == 0 { tint },
        align: (x, y) => align-of(x) + top,
        inset: (x: 4pt, y: 3pt),
        table.header(..b.header.map(h => text(weight: "bold", h))),
        ..b.rows.flatten(),
      )
    },
  )
}

// Figures float to the top or bottom of a page where they fit, so a tall one never
// leaves the rest of a page empty; place.flush() keeps them inside their part.
#let show-figure(b) = figure(
  placement: auto,
  image("/" + b.path, width: b.width_in * 1in),
  caption: [#b.caption #source-note(b.path)],
)

#let show-block(b) = {
  if b.kind == "text" {
    par(b.text)
  } else if b.kind == "prose" {
    eval(b.markup, mode: "markup")
  } else if b.kind == "quote" {
    block(
      width: 100%, inset: (x: 8pt, y: 6pt), stroke: (left: 2pt + accent), fill: tint,
      [#b.text \ #source-note("from " + b.source)],
    )
  } else if b.kind == "code" {
    figure(
      kind: raw,
      caption: b.caption,
      block(width: 100%, inset: 6pt, fill: tint, stroke: 0.5pt + rule, align(left, raw(b.text, lang: b.language, block: true))),
    )
  } else if b.kind == "table" {
    show-table(b)
  } else if b.kind == "figure" {
    show-figure(b)
  } else if b.kind == "media" {
    if b.still != none {
      figure(
        placement: auto,
        image("/" + b.still.path, width: b.still.width_in * 1in),
        caption: [#b.caption. On paper a filmstrip of the animation #raw(b.path), which the HTML report plays.],
      )
    } else if b.mime == "image/gif" {
      figure(
        placement: auto,
        image("/" + b.path, width: 60%),
        caption: [#b.caption. On paper the first frame of the animation #raw(b.path), which the HTML report plays.],
      )
    } else {
      par[#b.caption: the file #raw(b.path) (played in the HTML report).]
    }
  }
}

#let label-line(body) = block(above: 1em, below: 0.5em, text(weight: "bold", fill: accent, body))

#let show-section(s, depth) = {
  if depth == 1 {
    place.flush()
    pagebreak(weak: true)
  }
  heading(level: calc.min(depth, 4), s.title)
  if s.command != none {
    block(width: 100%, inset: 6pt, fill: rgb("#1d232b"), radius: 2pt,
      text(fill: tint, command-text("$ " + s.command)))
  }
  if s.notice != none { notice(s.notice) }
  if s.item != none {
    label-line[Question #s.item]
    block(width: 100%, inset: (x: 8pt, y: 6pt), stroke: (left: 3pt + accent), fill: tint,
      show-block(s.question))
    label-line[Answer]
    for b in s.answer { show-block(b) }
    label-line[Evidence from this run]
  }
  for b in s.blocks { show-block(b) }
  for sub in s.subsections { show-section(sub, depth + 1) }
}

// The title page: what ran, where, when.
#page[
  #v(3cm)
  #text(size: 22pt, weight: "bold", data.title)
  #v(0.5cm)
  #if data.notice != none { notice(data.notice) }
  #v(0.5cm)
  #set text(size: 9.5pt)
  #set par(justify: false)
  #table(
    columns: (auto, 1fr),
    stroke: none,
    inset: (x: 4pt, y: 4pt),
    ..data.facts.map(((label, value)) => (
      text(weight: "bold", fill: muted, label),
      if label == "Command line" { command-text(value) } else { value },
    )).flatten(),
  )
  #v(1fr)
  #text(size: 8pt, fill: muted)[Written by orl report from the files of the run; typeset by Typst.]
]

#outline(title: "Contents", depth: 2, indent: auto)

#for s in data.sections { show-section(s, 1) }
