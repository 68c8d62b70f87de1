//! A stored `ContactConfig` from before a field existed still reads, the field at its default.

use mocap_solver::ContactConfig;

#[test]
fn a_contact_config_missing_fields_takes_their_defaults() {
    let read: ContactConfig = serde_json::from_str(r#"{"gyro_threshold_rad_s": 1.5}"#).unwrap();
    assert_eq!(
        read,
        ContactConfig {
            gyro_threshold_rad_s: 1.5,
            ..ContactConfig::default()
        }
    );
}
