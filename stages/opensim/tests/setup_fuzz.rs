//! The setup-XML findings of fuzzing (tests/fuzz, afl.rs, target `setup`): messages that quote
//! the file's text (a value, a task's value_type, a file name, roxmltree's own message) carried
//! its line breaks, so the error was several lines. Each is now one line naming the file and
//! the item, with the break shown as `\n`.

use gaitlab_opensim::setup::{marker_set_from_str, ToolSetup};
use std::path::Path;

fn one_line(m: &str, file: &str, item: &str) {
    assert!(!m.contains('\n') && !m.contains('\r'), "{m:?}");
    assert!(m.starts_with(file), "{m}");
    assert!(m.contains(item), "{m}");
}

#[test]
fn a_number_with_a_line_break_is_a_one_line_error() {
    let f = Path::new("ik.xml");
    let xml = "<OpenSimDocument><InverseKinematicsTool><accuracy>100\n.0</accuracy></InverseKinematicsTool></OpenSimDocument>";
    let t = ToolSetup::parse(f, xml).unwrap();
    let m = t.accuracy().unwrap_err().to_string();
    one_line(&m, "ik.xml: <accuracy>: ", "'100\\n.0'");
}

#[test]
fn an_unknown_value_type_with_a_line_break_is_a_one_line_error() {
    let f = Path::new("ik.xml");
    let xml = "<OpenSimDocument><InverseKinematicsTool><IKTaskSet><objects>\
        <IKCoordinateTask name=\"knee\"><apply>true</apply><value_type>de\r\nfault_value</value_type></IKCoordinateTask>\
        </objects></IKTaskSet></InverseKinematicsTool></OpenSimDocument>";
    let t = ToolSetup::parse(f, xml).unwrap();
    let m = t.ik_task_set().unwrap_err().to_string();
    one_line(&m, "ik.xml: <value_type>: ", "task 'knee'");
}

#[test]
fn a_missing_file_name_with_a_line_break_is_a_one_line_error() {
    let f = Path::new("/nonexistent-dir/id.xml");
    let xml = "<OpenSimDocument><InverseDynamicsTool><external_loads_file>a\nb.xml</external_loads_file></InverseDynamicsTool></OpenSimDocument>";
    let t = ToolSetup::parse(f, xml).unwrap();
    let m = t.external_loads_file().unwrap_err().to_string();
    one_line(
        &m,
        "/nonexistent-dir/id.xml: <external_loads_file>: ",
        "a\\nb.xml' does not exist",
    );
}

#[test]
fn malformed_xml_is_a_one_line_error() {
    let f = Path::new("markers.xml");
    // afl's input: `<OpenSimDocument Version="20302"/` and a line break for the `>`
    let xml = "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"20302\"/\n>";
    let m = marker_set_from_str(f, xml).unwrap_err().to_string();
    one_line(&m, "markers.xml: <xml>: ", "expected '>' not '\\n' at 2:");
    let m = ToolSetup::parse(f, xml).err().unwrap().to_string();
    one_line(&m, "markers.xml: <xml>: ", "expected '>'");
}

fn tmp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gaitlab-setup-fuzz-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A seed of the `setup` target (OpenSim's IK setup) names its task set by file; with the file
/// missing the error named only that file, not the setup or the item.
#[test]
fn a_missing_task_set_file_names_the_setup_and_the_item() {
    let f = Path::new("/nonexistent-dir/ik.xml");
    let xml = "<OpenSimDocument><InverseKinematicsTool><IKTaskSet file=\"tasks.xml\"/></InverseKinematicsTool></OpenSimDocument>";
    let m = ToolSetup::parse(f, xml).unwrap().ik_task_set().unwrap_err().to_string();
    one_line(
        &m,
        "/nonexistent-dir/ik.xml: <IKTaskSet>: cannot read its file '/nonexistent-dir/tasks.xml': ",
        "",
    );
}

/// A setup whose IKTaskSet names the setup itself recursed until the stack overflowed (found
/// reading the code the fuzzer reached: afl's inputs cannot name an existing file).
#[test]
fn a_task_set_file_that_names_itself_is_an_error_not_a_stack_overflow() {
    let d = tmp_dir("self");
    let p = d.join("ik.xml");
    let xml = "<OpenSimDocument><InverseKinematicsTool><IKTaskSet file=\"ik.xml\"/></InverseKinematicsTool></OpenSimDocument>";
    std::fs::write(&p, xml).unwrap();
    let m = ToolSetup::parse(&p, xml)
        .unwrap()
        .ik_task_set()
        .unwrap_err()
        .to_string();
    one_line(&m, &p.display().to_string(), "<IKTaskSet>: names another file 'ik.xml'");
    // one level of file is still read
    let tasks = "<OpenSimDocument><IKTaskSet><objects><IKMarkerTask name=\"RASI\"><weight>10</weight></IKMarkerTask></objects></IKTaskSet></OpenSimDocument>";
    std::fs::write(d.join("tasks.xml"), tasks).unwrap();
    let xml = xml.replace("ik.xml", "tasks.xml");
    let set = ToolSetup::parse(&p, &xml).unwrap().ik_task_set().unwrap();
    assert_eq!(
        (set.markers.len(), set.markers[0].name.as_str(), set.markers[0].weight),
        (1, "RASI", 10.0)
    );
    std::fs::remove_dir_all(d).unwrap();
}
