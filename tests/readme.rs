//! The README's parameter table is the code's: every name, unit, default and range.

#[test]
fn readme_lists_every_parameter_as_the_code_has_it() {
    let readme = include_str!("../README.md");
    let start = readme
        .find("<!-- parameter table start -->")
        .expect("table start marker");
    let end = readme
        .find("<!-- parameter table end -->")
        .expect("table end marker");
    let table = &readme[start + "<!-- parameter table start -->\n".len()..end];
    assert_eq!(
        table,
        hopper_actuator::config::markdown_table(),
        "README parameter table is stale: paste `cargo run --example param_table`"
    );
}
