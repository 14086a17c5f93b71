//! The IOHeader's info node: the XML description of the streams (`<dv version="2.0">`,
//! `<node name="outInfo">`, one child node per stream id), parsed and written as DV does.

use super::{AedatError, Compression, StreamInfo, StreamKind, StreamSpec};

/// Parses the info node XML into the stream list. `offset` is the header's byte offset, for errors.
pub(crate) fn parse(xml: &str, file: &str, offset: u64) -> Result<Vec<StreamInfo>, AedatError> {
    let bad =
        |what: String| AedatError::format(file, offset, format!("an IOHeader info node {what}"));
    let doc =
        roxmltree::Document::parse(xml).map_err(|e| bad(format!("that is valid XML ({e})")))?;
    let dv = doc.root_element();
    if !dv.has_tag_name("dv") {
        return Err(bad(format!(
            "with root element <dv>, found <{}>",
            dv.tag_name().name()
        )));
    }
    let out_info = dv
        .children()
        .find(|n| n.has_tag_name("node") && n.attribute("name") == Some("outInfo"))
        .ok_or_else(|| bad("with a <node name=\"outInfo\">".to_string()))?;
    let mut streams: Vec<StreamInfo> = Vec::new();
    for node in out_info.children().filter(|n| n.has_tag_name("node")) {
        let pos = doc.text_pos_at(node.range().start);
        let at = format!("(line {}, column {})", pos.row, pos.col);
        let id_text = node.attribute("name").unwrap_or("");
        let id: i32 = id_text.parse().map_err(|_| {
            bad(format!(
                "stream node {at} named by an integer id, found {id_text:?}"
            ))
        })?;
        if streams.iter().any(|s| s.id == id) {
            return Err(bad(format!(
                "stream node {at} with a unique id, {id} repeats"
            )));
        }
        let attr = |n: roxmltree::Node, key: &str| -> Option<String> {
            n.children()
                .find(|c| c.has_tag_name("attr") && c.attribute("key") == Some(key))
                .map(|c| c.text().unwrap_or("").trim().to_string())
        };
        let type_identifier = attr(node, "typeIdentifier")
            .ok_or_else(|| bad(format!("stream node {at} with a typeIdentifier attr")))?;
        let name = attr(node, "originalOutputName").unwrap_or_else(|| id.to_string());
        let mut size = None;
        if let Some(infon) = node
            .children()
            .find(|c| c.has_tag_name("node") && c.attribute("name") == Some("info"))
            && let (Some(x), Some(y)) = (attr(infon, "sizeX"), attr(infon, "sizeY"))
        {
            {
                let x: u16 = x.parse().map_err(|_| {
                    bad(format!("stream {id} {at}: sizeX as 0..65535, found {x:?}"))
                })?;
                let y: u16 = y.parse().map_err(|_| {
                    bad(format!("stream {id} {at}: sizeY as 0..65535, found {y:?}"))
                })?;
                size = Some((x, y));
            }
        }
        streams.push(StreamInfo {
            id,
            name,
            kind: StreamKind::from_identifier(&type_identifier),
            type_identifier,
            size,
        });
    }
    if streams.is_empty() {
        return Err(bad("that describes at least one stream".to_string()));
    }
    Ok(streams)
}

fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c => o.push(c),
        }
    }
    o
}

/// The DV camera name written as each stream's `info/source`.
pub(crate) const SOURCE_NAME: &str = "DAVIS346_uavsafe";

/// Writes the info node XML for `streams` (stream id = index), in DV's layout.
pub(crate) fn write(streams: &[StreamSpec], compression: Compression) -> String {
    let mut x =
        String::from("<dv version=\"2.0\">\n    <node name=\"outInfo\" path=\"/outInfo/\">\n");
    for (id, s) in streams.iter().enumerate() {
        let (ident, desc) = match s.kind {
            StreamKind::Events => ("EVTS", "Array of events (polarity ON/OFF)."),
            StreamKind::Frames => ("FRME", "Standard frame (8-bit image)."),
            StreamKind::Imu => ("IMUS", "Inertial Measurement Unit data samples."),
            StreamKind::Triggers => ("TRIG", "External triggers and special signals."),
            StreamKind::Other => ("", "Custom data type output."),
        };
        let a = |k: &str, t: &str, v: &str| {
            format!(
                "            <attr key=\"{k}\" type=\"{t}\">{}</attr>\n",
                escape(v)
            )
        };
        x += &format!("        <node name=\"{id}\" path=\"/outInfo/{id}/\">\n");
        x += &a("compression", "string", compression.dv_name());
        x += &a("originalModuleName", "string", "uavsafe");
        x += &a("originalOutputName", "string", &s.name);
        x += &a("typeDescription", "string", desc);
        x += &a("typeIdentifier", "string", ident);
        x += &format!("            <node name=\"info\" path=\"/outInfo/{id}/info/\">\n");
        let b = |k: &str, t: &str, v: &str| {
            format!(
                "                <attr key=\"{k}\" type=\"{t}\">{}</attr>\n",
                escape(v)
            )
        };
        if let Some((w, h)) = s.size {
            x += &b("sizeX", "int", &w.to_string());
            x += &b("sizeY", "int", &h.to_string());
        }
        x += &b("source", "string", SOURCE_NAME);
        x += "            </node>\n        </node>\n";
    }
    x += "    </node>\n</dv>\n";
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_info_node_parses_back() {
        let specs = [
            StreamSpec::new("ev<&>\"s'", StreamKind::Events, Some((346, 260))),
            StreamSpec::new("imu", StreamKind::Imu, None),
        ];
        let xml = write(&specs, Compression::Zstd);
        assert!(xml.contains("<attr key=\"compression\" type=\"string\">ZSTD</attr>"));
        let s = parse(&xml, "f", 14).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].id, s[0].name.as_str()), (0, "ev<&>\"s'"));
        assert_eq!(
            (s[0].kind, s[0].size),
            (StreamKind::Events, Some((346, 260)))
        );
        assert_eq!((s[1].type_identifier.as_str(), s[1].size), ("IMUS", None));
    }

    #[test]
    fn duplicate_ids_and_bad_sizes_are_errors() {
        let one = "<node name=\"0\"><attr key=\"typeIdentifier\">EVTS</attr></node>";
        let xml = format!("<dv><node name=\"outInfo\">{one}{one}</node></dv>");
        let e = parse(&xml, "f", 14).unwrap_err().to_string();
        assert!(e.contains("0 repeats"), "{e}");
        let xml = "<dv><node name=\"outInfo\"><node name=\"0\"><attr key=\"typeIdentifier\">EVTS</attr>\
                   <node name=\"info\"><attr key=\"sizeX\">-3</attr><attr key=\"sizeY\">2</attr></node>\
                   </node></node></dv>";
        let e = parse(xml, "f", 14).unwrap_err().to_string();
        assert!(e.contains("sizeX") && e.contains("-3"), "{e}");
    }
}
