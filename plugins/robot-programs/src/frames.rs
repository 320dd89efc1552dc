//! The frames a controller predefines: programs use them without declaring them.

use nalgebra::Isometry3;
use robcal_sdk::{Program, ProgramFrame};

/// The flange as a tool (RAPID's `tool0`, KRL tool number 0).
pub const FLANGE: &str = "tool0";
/// The robot's base frame as a work object (RAPID's `wobj0`, KRL base number 0).
pub const ROBOT_BASE: &str = "wobj0";

/// Adds to `program`'s frames the flange and the robot's base frame (identity, line 0) where
/// a target uses them and the program does not declare them.
pub fn add_predefined(program: &mut Program) {
    let uses = |name: &str, of: fn(&robcal_sdk::ProgramTarget) -> Option<&String>| {
        program
            .targets
            .iter()
            .any(|t| of(t).is_some_and(|n| n.eq_ignore_ascii_case(name)))
    };
    let declared = |frames: &[ProgramFrame], name: &str| {
        frames.iter().any(|f| f.name.eq_ignore_ascii_case(name))
    };
    let predefined = |name: &str| ProgramFrame {
        name: name.to_owned(),
        pose: Isometry3::identity(),
        line: 0,
    };
    if uses(FLANGE, |t| t.tool.as_ref()) && !declared(&program.tools, FLANGE) {
        program.tools.push(predefined(FLANGE));
    }
    if uses(ROBOT_BASE, |t| t.work_object.as_ref()) && !declared(&program.work_objects, ROBOT_BASE)
    {
        program.work_objects.push(predefined(ROBOT_BASE));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Krl, Rapid};
    use robcal_sdk::ProgramFormat;

    fn predefined(frames: &[ProgramFrame]) -> Vec<&str> {
        frames
            .iter()
            .filter(|f| f.line == 0)
            .inspect(|f| assert_eq!(f.pose, Isometry3::identity(), "{}", f.name))
            .map(|f| f.name.as_str())
            .collect()
    }

    #[test]
    fn the_flange_and_the_robots_base_are_declared_where_a_program_uses_them() {
        let module = "MODULE M\n  PERS tooldata tGun:=[TRUE,[[0,0,200],[1,0,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];\n  PROC main()\n    MoveL [[900,0,1100],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\n  ENDPROC\nENDMODULE\n";
        let program = Rapid.parse(module).unwrap();
        assert_eq!(predefined(&program.tools), ["tool0"]);
        assert_eq!(predefined(&program.work_objects), ["wobj0"]);
        // A program that uses neither declares neither.
        let gun = module.replace("fine, tool0", "fine, tGun\\WObj:=wTable");
        let program = Rapid.parse(&gun).unwrap();
        assert!(predefined(&program.tools).is_empty());
        assert!(predefined(&program.work_objects).is_empty());

        let dat = "DECL E6POS XP1={X 1,Y 2,Z 3,A 0,B 0,C 0}\nDECL FDAT FP1={TOOL_NO 0,BASE_NO 2}\n";
        let program = Krl.parse(dat).unwrap();
        assert_eq!(predefined(&program.tools), ["tool0"]);
        assert!(predefined(&program.work_objects).is_empty());
        assert_eq!(
            program.targets[0].work_object.as_deref(),
            Some("BASE_DATA[2]")
        );
    }
}
