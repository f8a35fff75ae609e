<?xml version="1.0"?>
<!-- Suppressions for `make proof-cppcheck` (cppcheck 2.10 on firmware/src), each with its
     reason. Keep every entry as narrow as cppcheck allows (file and symbol). -->
<suppressions>
  <!-- ctrl.c, sbms_ctrl_step: `o = (out != 0) ? out : &local;` takes the address of an
       uninitialized local, which reads nothing; every field of *o is written before it is
       read. cppcheck 2.10 reports taking the address as a use (a false positive). -->
  <suppress>
    <id>uninitvar</id>
    <fileName>firmware/src/ctrl.c</fileName>
    <symbolName>&amp;local</symbolName>
  </suppress>
  <!-- variableScope ("the scope of variable x can be reduced"): the core mostly
       declares locals at the top of a function or block, so that a frame's contents are
       visible in one place (the frames are what proof-stack bounds). A style choice, not
       a defect; every other style check stays on. -->
  <suppress>
    <id>variableScope</id>
  </suppress>
</suppressions>
