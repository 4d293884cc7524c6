//! The clean plate: people and vehicles cut out of the photo and filled.

pub mod inpaint;
