//! Bad robot descriptions fail with the right error, naming the file and the element.

use std::path::Path;

use herd_kinematics::{Chain, KinematicsError};

/// A three-link chain `base -> a -> tip`, with `extra` spliced in before `</robot>`.
fn urdf(extra: &str) -> String {
    format!(
        r#"<robot name="test">
  <link name="base"/><link name="a"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="tip"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  {extra}
</robot>"#
    )
}

fn load(text: &str, base: &str, tip: &str) -> Result<Chain, KinematicsError> {
    Chain::from_urdf_str(text, "robots/test.urdf", base, tip)
}

fn message_names(error: &KinematicsError, words: &[&str]) {
    let message = error.to_string();
    for word in words {
        assert!(message.contains(word), "`{message}` does not name `{word}`");
    }
}

#[test]
fn the_valid_fixture_loads() {
    let chain = load(&urdf(""), "base", "tip").unwrap();
    assert_eq!(chain.dof(), 2);
    assert_eq!(chain.source(), "robots/test.urdf");
}

#[test]
fn malformed_text_is_reported_with_the_parser_message() {
    let error = load("<robot name=\"x\"><link name=\"base\">", "base", "tip").unwrap_err();
    assert!(
        matches!(error, KinematicsError::MalformedUrdf { .. }),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "malformed URDF"]);
    // A joint without a child element is malformed too.
    let text = urdf(r#"<joint name="broken" type="fixed"><parent link="a"/></joint>"#);
    let error = load(&text, "base", "tip").unwrap_err();
    assert!(
        matches!(error, KinematicsError::MalformedUrdf { .. }),
        "{error:?}"
    );
}

#[test]
fn missing_links_are_named() {
    let error = load(&urdf(""), "base", "hand").unwrap_err();
    assert!(
        matches!(&error, KinematicsError::MissingLink { link, .. } if link == "hand"),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "`hand`", "tip link"]);
    let error = load(&urdf(""), "world", "tip").unwrap_err();
    message_names(&error, &["`world`", "base link"]);
    // A joint whose child link is not declared.
    let text =
        urdf(r#"<joint name="j3" type="fixed"><parent link="tip"/><child link="ghost"/></joint>"#);
    let error = load(&text, "base", "tip").unwrap_err();
    assert!(matches!(&error, KinematicsError::MissingLink { link, .. } if link == "ghost"));
    message_names(&error, &["robots/test.urdf", "`ghost`", "joint `j3`"]);
}

#[test]
fn missing_joints_are_named() {
    let text = urdf(
        r#"<link name="finger"/>
  <joint name="j3" type="prismatic"><parent link="tip"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" velocity="0.2" effort="20"/>
    <mimic joint="no_such_joint"/></joint>"#,
    );
    let error = load(&text, "base", "tip").unwrap_err();
    assert!(
        matches!(&error, KinematicsError::MissingJoint { joint, .. } if joint == "no_such_joint"),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "`no_such_joint`", "`j3`"]);
    let chain = load(&urdf(""), "base", "tip").unwrap();
    let error = chain.joint_index("elbow").unwrap_err();
    assert!(matches!(&error, KinematicsError::MissingJoint { joint, .. } if joint == "elbow"));
    message_names(&error, &["robots/test.urdf", "`elbow`"]);
}

#[test]
fn a_link_with_two_parents_is_not_a_serial_chain() {
    let text = urdf(
        r#"<joint name="j_loop" type="fixed"><parent link="base"/><child link="tip"/></joint>"#,
    );
    let error = load(&text, "base", "tip").unwrap_err();
    assert!(
        matches!(&error, KinematicsError::NotSerialChain { link, .. } if link == "tip"),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "`tip`", "`j2`", "`j_loop`"]);
}

#[test]
fn unconnected_base_and_tip_are_not_a_serial_chain() {
    // A second tree, and the tip asked below a link that is not its ancestor.
    let text = urdf(
        r#"<link name="table"/><link name="block"/>
  <joint name="place" type="fixed"><parent link="table"/><child link="block"/></joint>"#,
    );
    let error = load(&text, "base", "block").unwrap_err();
    assert!(
        matches!(&error, KinematicsError::NotSerialChain { link, .. } if link == "block"),
        "{error:?}"
    );
    message_names(
        &error,
        &["robots/test.urdf", "`block`", "`base`", "`table`"],
    );
    // Base and tip swapped: walking up from `base` never meets `tip`.
    let error = load(&urdf(""), "tip", "base").unwrap_err();
    assert!(
        matches!(error, KinematicsError::NotSerialChain { .. }),
        "{error:?}"
    );
}

#[test]
fn unsupported_and_invalid_joints_are_named() {
    let text = urdf(
        r#"<link name="free"/>
  <joint name="j_free" type="floating"><parent link="tip"/><child link="free"/></joint>"#,
    );
    let error = load(&text, "base", "free").unwrap_err();
    assert!(
        matches!(error, KinematicsError::UnsupportedJoint { .. }),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "`j_free`", "floating"]);

    let text = urdf(
        r#"<link name="c"/>
  <joint name="j_nolimit" type="revolute"><parent link="tip"/><child link="c"/>
    <axis xyz="0 0 1"/></joint>"#,
    );
    let error = load(&text, "base", "c").unwrap_err();
    assert!(
        matches!(error, KinematicsError::InvalidJoint { .. }),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "`j_nolimit`", "limit"]);

    let text = urdf(
        r#"<link name="c"/>
  <joint name="j_axis" type="continuous"><parent link="tip"/><child link="c"/>
    <axis xyz="0 0 0"/><limit velocity="1" effort="1"/></joint>"#,
    );
    let error = load(&text, "base", "c").unwrap_err();
    message_names(&error, &["`j_axis`", "axis"]);
}

#[test]
fn an_unreadable_file_is_named() {
    let path = Path::new("/nonexistent/robots/arm.urdf");
    let error = Chain::from_urdf_file(path, "base", "tip").unwrap_err();
    assert!(
        matches!(error, KinematicsError::FileUnreadable { .. }),
        "{error:?}"
    );
    message_names(&error, &["/nonexistent/robots/arm.urdf"]);
}

#[test]
fn duplicate_link_or_joint_names_are_refused() {
    let text = urdf(r#"<link name="a"/>"#);
    let error = load(&text, "base", "tip").unwrap_err();
    assert!(
        matches!(&error, KinematicsError::DuplicateName { element: "link", name, .. } if name == "a"),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "link `a`", "twice"]);

    let text = urdf(
        r#"<link name="c"/>
  <joint name="j2" type="fixed"><parent link="tip"/><child link="c"/></joint>"#,
    );
    let error = load(&text, "base", "tip").unwrap_err();
    assert!(
        matches!(&error, KinematicsError::DuplicateName { element: "joint", name, .. } if name == "j2"),
        "{error:?}"
    );
    message_names(&error, &["robots/test.urdf", "joint `j2`", "twice"]);
}

#[test]
fn non_finite_origins_axes_and_limits_name_the_joint() {
    for (label, joint, words) in [
        (
            "origin",
            r#"<joint name="j_bad" type="revolute"><parent link="tip"/><child link="c"/>
    <origin xyz="0 NaN 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>"#,
            &["origin"][..],
        ),
        (
            "axis",
            r#"<joint name="j_bad" type="revolute"><parent link="tip"/><child link="c"/>
    <axis xyz="0 inf 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>"#,
            &["axis"][..],
        ),
        (
            "limit",
            r#"<joint name="j_bad" type="prismatic"><parent link="tip"/><child link="c"/>
    <axis xyz="1 0 0"/><limit lower="0.04" upper="0" velocity="1" effort="1"/></joint>"#,
            &["limit", "lower 0.04 upper 0"][..],
        ),
        (
            "velocity",
            r#"<joint name="j_bad" type="revolute"><parent link="tip"/><child link="c"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="NaN" effort="1"/></joint>"#,
            &["velocity"][..],
        ),
    ] {
        let text = urdf(&format!(r#"<link name="c"/>{joint}"#));
        let error = load(&text, "base", "c").unwrap_err();
        assert!(
            matches!(&error, KinematicsError::InvalidJoint { joint, .. } if joint == "j_bad"),
            "{label}: {error:?}"
        );
        message_names(&error, &["robots/test.urdf", "`j_bad`"]);
        message_names(&error, words);
    }
}
