//! Reading a URDF file: links, joints with their origins, axes, limits, and where each origin
//! sits in the text (for rewriting it in place).

use std::collections::{HashMap, HashSet};
use std::ops::Range;

use anyhow::{Context, bail};

/// A URDF joint type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UrdfJointType {
    /// Rotation about the axis within limits.
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis within limits.
    Prismatic,
    /// No motion.
    Fixed,
    /// Six-DOF free joint (not a serial-robot joint).
    Floating,
    /// Planar free joint (not a serial-robot joint).
    Planar,
}

impl UrdfJointType {
    fn parse(s: &str) -> Option<UrdfJointType> {
        Some(match s {
            "revolute" => UrdfJointType::Revolute,
            "continuous" => UrdfJointType::Continuous,
            "prismatic" => UrdfJointType::Prismatic,
            "fixed" => UrdfJointType::Fixed,
            "floating" => UrdfJointType::Floating,
            "planar" => UrdfJointType::Planar,
            _ => return None,
        })
    }

    /// The name used in URDF files.
    pub fn as_str(self) -> &'static str {
        match self {
            UrdfJointType::Revolute => "revolute",
            UrdfJointType::Continuous => "continuous",
            UrdfJointType::Prismatic => "prismatic",
            UrdfJointType::Fixed => "fixed",
            UrdfJointType::Floating => "floating",
            UrdfJointType::Planar => "planar",
        }
    }
}

/// Where a joint's `<origin>` is in the file text (byte ranges).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OriginText {
    /// The joint has no `<origin>`: a new element goes at `insert_at` (the start of the
    /// joint's first child element), indented by `indent`.
    Missing {
        /// Byte offset to insert at.
        insert_at: usize,
        /// The whitespace before that child on its line.
        indent: String,
    },
    /// The joint has an `<origin>`; the value ranges of its attributes (without quotes), and
    /// where a missing attribute can be inserted (after the last attribute or the tag name).
    Present {
        /// Value range of `xyz`, if written.
        xyz: Option<Range<usize>>,
        /// Value range of `rpy`, if written.
        rpy: Option<Range<usize>>,
        /// Byte offset where a missing attribute is inserted.
        insert_at: usize,
    },
}

/// One `<joint>` element.
#[derive(Debug, Clone)]
pub struct UrdfJoint {
    /// `name` attribute.
    pub name: String,
    /// `type` attribute.
    pub kind: UrdfJointType,
    /// `<parent link>`.
    pub parent: String,
    /// `<child link>`.
    pub child: String,
    /// `<origin xyz>` (m; zero when absent).
    pub xyz: [f64; 3],
    /// `<origin rpy>` (rad, fixed-axis roll–pitch–yaw, R = Rz(y)·Ry(p)·Rx(r); zero when
    /// absent).
    pub rpy: [f64; 3],
    /// `<axis xyz>` normalised (URDF's default (1, 0, 0) when absent).
    pub axis: [f64; 3],
    /// `<limit lower upper>` (rad or m), if the element is there.
    pub limits: Option<(f64, f64)>,
    /// The joint named by `<mimic joint>`, if any.
    pub mimic: Option<String>,
    /// `file:line:column` of the `<joint>` element, for messages.
    pub at: String,
    /// Where the origin is written.
    pub origin_text: OriginText,
}

/// A parsed URDF file.
#[derive(Debug, Clone)]
pub struct Urdf {
    /// The file name used in messages.
    pub file: String,
    /// `<robot name>`.
    pub robot: String,
    /// Link names, in file order.
    pub links: Vec<String>,
    /// Joints, in file order.
    pub joints: Vec<UrdfJoint>,
    /// Byte offset of the closing `</robot>` tag, where new elements are appended.
    pub close_at: usize,
    /// The whitespace before the first link or joint on its line: one level of indentation.
    pub indent: String,
}

/// `file:line:column` of a byte offset.
fn position(doc: &roxmltree::Document<'_>, file: &str, offset: usize) -> String {
    let p = doc.text_pos_at(offset);
    format!("{file}:{}:{}", p.row, p.col)
}

struct Reader<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    file: &'a str,
}

impl<'input> Reader<'_, 'input> {
    fn at(&self, node: roxmltree::Node<'_, '_>) -> String {
        position(self.doc, self.file, node.range().start)
    }

    fn required<'n>(
        &self,
        node: roxmltree::Node<'n, 'input>,
        attr: &str,
        what: &str,
    ) -> anyhow::Result<&'n str> {
        match node.attribute(attr) {
            Some(v) if !v.trim().is_empty() => Ok(v),
            _ => bail!(
                "{}: {what}: <{}> needs a non-empty `{attr}` attribute",
                self.at(node),
                node.tag_name().name()
            ),
        }
    }

    /// An attribute of `n` finite numbers separated by whitespace.
    fn numbers<const N: usize>(
        &self,
        node: roxmltree::Node<'_, '_>,
        attr: &str,
        what: &str,
    ) -> anyhow::Result<Option<[f64; N]>> {
        let Some(a) = node.attribute_node(attr) else {
            return Ok(None);
        };
        let text = a.value();
        let values: Vec<Option<f64>> = text
            .split_whitespace()
            .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        match <[Option<f64>; N]>::try_from(values) {
            Ok(arr) if arr.iter().all(Option::is_some) => Ok(Some(arr.map(|v| v.unwrap_or(0.0)))),
            _ => bail!(
                "{}: {what}: <{} {attr}=\"{text}\"> must be {N} finite number(s) separated by spaces",
                position(self.doc, self.file, a.range().start),
                node.tag_name().name()
            ),
        }
    }

    fn child<'n>(
        &self,
        node: roxmltree::Node<'n, 'input>,
        tag: &str,
        what: &str,
    ) -> anyhow::Result<Option<roxmltree::Node<'n, 'input>>> {
        let mut found = node.children().filter(|c| c.has_tag_name(tag));
        let first = found.next();
        if let Some(second) = found.next() {
            bail!("{}: {what}: more than one <{tag}>", self.at(second));
        }
        Ok(first)
    }

    fn joint(&self, node: roxmltree::Node<'_, 'input>) -> anyhow::Result<UrdfJoint> {
        let name = self.required(node, "name", "joint")?.to_owned();
        let what = format!("joint `{name}`");
        let type_text = self.required(node, "type", &what)?;
        let Some(kind) = UrdfJointType::parse(type_text) else {
            bail!(
                "{}: {what}: unknown type `{type_text}` (expected revolute, continuous, prismatic, fixed, floating or planar)",
                self.at(node)
            );
        };
        let link_of = |tag: &str| -> anyhow::Result<String> {
            let Some(c) = self.child(node, tag, &what)? else {
                bail!("{}: {what}: missing <{tag} link=\"...\"/>", self.at(node));
            };
            Ok(self.required(c, "link", &what)?.to_owned())
        };
        let parent = link_of("parent")?;
        let child = link_of("child")?;
        let origin = self.child(node, "origin", &what)?;
        let (xyz, rpy, origin_text) = match origin {
            Some(o) => {
                let xyz = self.numbers::<3>(o, "xyz", &what)?;
                let rpy = self.numbers::<3>(o, "rpy", &what)?;
                let value_range = |a: &str| o.attribute_node(a).map(|a| a.range_value());
                let tag_end = o.range().start + 1 + o.tag_name().name().len();
                let insert_at = o
                    .attributes()
                    .map(|a| a.range().end)
                    .max()
                    .unwrap_or(tag_end);
                (
                    xyz.unwrap_or_default(),
                    rpy.unwrap_or_default(),
                    OriginText::Present {
                        xyz: value_range("xyz"),
                        rpy: value_range("rpy"),
                        insert_at,
                    },
                )
            }
            None => {
                let first = node
                    .children()
                    .find(|c| c.is_element())
                    .context("a joint with <parent> has a first child element")?;
                let insert_at = first.range().start;
                let line_start = self.doc.input_text()[..insert_at]
                    .rfind('\n')
                    .map_or(0, |i| i + 1);
                let before = &self.doc.input_text()[line_start..insert_at];
                let indent = if before.trim().is_empty() {
                    before.to_owned()
                } else {
                    String::new()
                };
                (
                    [0.0; 3],
                    [0.0; 3],
                    OriginText::Missing { insert_at, indent },
                )
            }
        };
        let axis = match self.child(node, "axis", &what)? {
            Some(a) => self
                .numbers::<3>(a, "xyz", &what)?
                .unwrap_or([1.0, 0.0, 0.0]),
            None => [1.0, 0.0, 0.0],
        };
        let norm = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        let moving = matches!(
            kind,
            UrdfJointType::Revolute | UrdfJointType::Continuous | UrdfJointType::Prismatic
        );
        if moving && norm < 1e-9 {
            bail!(
                "{}: {what}: <axis xyz> is the zero vector, expected a direction",
                self.at(node)
            );
        }
        let axis = if norm > 0.0 {
            axis.map(|v| v / norm)
        } else {
            axis
        };
        let limits = match self.child(node, "limit", &what)? {
            Some(l) => {
                let one = |attr: &str| -> anyhow::Result<f64> {
                    Ok(self.numbers::<1>(l, attr, &what)?.map_or(0.0, |[v]| v))
                };
                Some((one("lower")?, one("upper")?))
            }
            None => None,
        };
        let mimic = match self.child(node, "mimic", &what)? {
            Some(m) => Some(self.required(m, "joint", &what)?.to_owned()),
            None => None,
        };
        Ok(UrdfJoint {
            name,
            kind,
            parent,
            child,
            xyz,
            rpy,
            axis,
            limits,
            mimic,
            at: self.at(node),
            origin_text,
        })
    }
}

impl Urdf {
    /// Parses URDF text; `file` names it in every message (`file:line:column: …`).
    pub fn parse(text: &str, file: &str) -> anyhow::Result<Urdf> {
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| anyhow::anyhow!("{file}: not well-formed XML: {e}"))?;
        let root = doc.root_element();
        if !root.has_tag_name("robot") {
            bail!(
                "{}: the root element is <{}>, expected <robot> (a URDF file)",
                position(&doc, file, root.range().start),
                root.tag_name().name()
            );
        }
        let reader = Reader { doc: &doc, file };
        let robot = root.attribute("name").unwrap_or("").to_owned();
        let mut links = Vec::new();
        let mut seen = HashSet::new();
        for l in root.children().filter(|c| c.has_tag_name("link")) {
            let name = reader.required(l, "name", "link")?.to_owned();
            if !seen.insert(name.clone()) {
                bail!("{}: duplicate link name `{name}`", reader.at(l));
            }
            links.push(name);
        }
        let mut joints: Vec<UrdfJoint> = Vec::new();
        let mut child_of: HashMap<String, String> = HashMap::new();
        for j in root.children().filter(|c| c.has_tag_name("joint")) {
            let joint = reader.joint(j)?;
            if joints.iter().any(|o| o.name == joint.name) {
                bail!("{}: duplicate joint name `{}`", joint.at, joint.name);
            }
            for link in [&joint.parent, &joint.child] {
                if !seen.contains(link) {
                    bail!(
                        "{}: joint `{}`: link `{link}` is not defined (no <link name=\"{link}\">)",
                        joint.at,
                        joint.name
                    );
                }
            }
            if let Some(other) = child_of.insert(joint.child.clone(), joint.name.clone()) {
                bail!(
                    "{}: joint `{}`: link `{}` is already the child of joint `{other}` (a URDF is a tree)",
                    joint.at,
                    joint.name,
                    joint.child
                );
            }
            joints.push(joint);
        }
        // The end tag is the last thing in the root element's range; `<robot/>` has none.
        let inside = &text[..root.range().end];
        let close_at = match inside.rfind("</") {
            Some(at) if !inside.ends_with("/>") => at,
            _ => bail!(
                "{}: <robot/> is empty: a URDF needs links and joints",
                position(&doc, file, root.range().start)
            ),
        };
        let indent = root
            .children()
            .find(|c| c.has_tag_name("link") || c.has_tag_name("joint"))
            .map(|c| {
                let start = c.range().start;
                let line = text[..start].rfind('\n').map_or(0, |i| i + 1);
                text[line..start].to_owned()
            })
            .filter(|i| i.trim().is_empty() && !i.is_empty())
            .unwrap_or_else(|| "  ".to_owned());
        Ok(Urdf {
            file: file.to_owned(),
            robot,
            links,
            joints,
            close_at,
            indent,
        })
    }

    /// The joints from link `base` to link `tip`, base first. Errors name the file and the
    /// link when a link is missing or the tip does not descend from the base.
    pub fn chain(&self, base: &str, tip: &str) -> anyhow::Result<Vec<&UrdfJoint>> {
        for (role, link) in [("base", base), ("tip", tip)] {
            if !self.links.iter().any(|l| l == link) {
                bail!(
                    "{}: no link named `{link}` (the {role} link; links: {})",
                    self.file,
                    self.links.join(", ")
                );
            }
        }
        if base == tip {
            bail!(
                "{}: base and tip are the same link `{base}`: the chain has no joint",
                self.file
            );
        }
        let mut chain = Vec::new();
        let mut link = tip;
        while link != base {
            let Some(joint) = self.joints.iter().find(|j| j.child == link) else {
                bail!(
                    "{}: link `{tip}` does not descend from link `{base}`: going up from the tip, link `{link}` is a root (no joint has it as child){}",
                    self.file,
                    if chain.is_empty() {
                        String::new()
                    } else {
                        format!(
                            " after joints {}",
                            chain
                                .iter()
                                .map(|j: &&UrdfJoint| format!("`{}`", j.name))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    }
                );
            };
            chain.push(joint);
            link = &joint.parent;
        }
        chain.reverse();
        Ok(chain)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO: &str = r#"<?xml version="1.0"?>
<robot name="two">
  <link name="a"/>
  <link name="b"/>
  <link name="c"/>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0.5"/>
    <parent link="a"/>
    <child link="b"/>
    <axis xyz="0 0 2"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="fixed">
    <parent link="b"/>
    <child link="c"/>
  </joint>
</robot>
"#;

    #[test]
    fn reads_joints_origins_axes_and_their_text_ranges() {
        let u = Urdf::parse(TWO, "two.urdf").unwrap();
        assert_eq!(u.robot, "two");
        assert_eq!(u.links, ["a", "b", "c"]);
        let j1 = &u.joints[0];
        assert_eq!(j1.kind, UrdfJointType::Revolute);
        assert_eq!(j1.xyz, [0.0, 0.0, 0.1]);
        assert_eq!(j1.rpy, [0.0, 0.0, 0.5]);
        assert_eq!(j1.axis, [0.0, 0.0, 1.0]);
        assert_eq!(j1.limits, Some((-1.0, 1.0)));
        assert_eq!(j1.at, "two.urdf:6:3");
        let OriginText::Present { xyz, rpy, .. } = &j1.origin_text else {
            panic!("j1 has an origin");
        };
        assert_eq!(&TWO[xyz.clone().unwrap()], "0 0 0.1");
        assert_eq!(&TWO[rpy.clone().unwrap()], "0 0 0.5");
        let OriginText::Missing { insert_at, indent } = &u.joints[1].origin_text else {
            panic!("j2 has no origin");
        };
        assert!(TWO[*insert_at..].starts_with("<parent link=\"b\"/>"));
        assert_eq!(indent, "    ");
        // URDF's default axis is x.
        assert_eq!(u.joints[1].axis, [1.0, 0.0, 0.0]);
        // New elements go before the closing tag, indented as the file's own.
        assert!(TWO[u.close_at..].starts_with("</robot>"));
        assert_eq!(u.indent, "  ");
    }

    #[test]
    fn finds_the_chain_and_names_missing_or_disconnected_links() {
        let u = Urdf::parse(TWO, "two.urdf").unwrap();
        let names: Vec<&str> = u
            .chain("a", "c")
            .unwrap()
            .iter()
            .map(|j| j.name.as_str())
            .collect();
        assert_eq!(names, ["j1", "j2"]);
        let e = u.chain("a", "nope").unwrap_err().to_string();
        assert!(e.contains("two.urdf") && e.contains("`nope`"), "{e}");
        let e = u.chain("b", "a").unwrap_err().to_string();
        assert!(e.contains("does not descend") && e.contains("`a`"), "{e}");
    }

    #[test]
    fn bad_numbers_name_the_file_line_joint_and_attribute() {
        let bad = TWO.replace("0 0 0.1", "0 zero 0.1");
        let e = Urdf::parse(&bad, "two.urdf").unwrap_err().to_string();
        assert!(
            e.starts_with("two.urdf:7:") && e.contains("joint `j1`") && e.contains("xyz"),
            "{e}"
        );
        let short = TWO.replace("rpy=\"0 0 0.5\"", "rpy=\"0 0\"");
        let e = Urdf::parse(&short, "two.urdf").unwrap_err().to_string();
        assert!(e.contains("rpy") && e.contains("3 finite"), "{e}");
        let nan = TWO.replace("upper=\"1\"", "upper=\"nan\"");
        let e = Urdf::parse(&nan, "two.urdf").unwrap_err().to_string();
        assert!(e.contains("upper") && e.contains("joint `j1`"), "{e}");
    }

    #[test]
    fn undefined_links_and_malformed_xml_are_errors() {
        let e = Urdf::parse(
            &TWO.replace("<child link=\"c\"/>", "<child link=\"d\"/>"),
            "t.urdf",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("joint `j2`") && e.contains("`d` is not defined"),
            "{e}"
        );
        let e = Urdf::parse("<robot><link name=\"a\">", "t.urdf")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.urdf: not well-formed XML"), "{e}");
        let e = Urdf::parse("<sdf/>", "t.urdf").unwrap_err().to_string();
        assert!(e.contains("expected <robot>"), "{e}");
    }
}
